"""The run summary from blocks of arrays: locks, unlocks, faults and engagements of a known
sequence, the same wherever the blocks split it and when fed sample by sample."""

import numpy as np
import pytest

from clutch_sim.analysis.summary import ClutchSeries, SummaryBuilder
from clutch_sim.model.plant import Sample

TICKS = 100
SPIKE_TICK, SPIKE_W = 20, 1000.0


def known_run() -> ClutchSeries:
    """1 ms ticks: slipping under load from 10 ms, locked 30-49 ms, slipping again from
    50 ms (the torque broke it away), released at 60 ms, faulted 70-79 ms."""
    tick = np.arange(TICKS)
    engaged = (tick >= 10) & (tick < 60)
    locked = (tick >= 30) & (tick < 50)
    faulted = (tick >= 70) & (tick < 80)
    power_w = tick.astype(float)
    power_w[SPIKE_TICK] = SPIKE_W
    heat_j = 2.0 * tick  # any increasing heat: the energies are its differences
    temperature_k = 300.0 + np.minimum(tick, 64)
    return ClutchSeries(tick * 1e-3, locked, engaged, faulted, temperature_k, heat_j, power_w,
                        100.0 - tick, tick * 0.5)


def check(summary) -> None:
    assert summary.lock_times_s == [0.030]
    assert summary.unlock_times_s == [0.050]
    assert summary.fault_times_s == [0.070]
    assert summary.fault_cleared_times_s == [0.080]
    first, second = summary.engagements
    assert (first.start_s, first.lock_s, first.end_s) == (0.010, 0.030, 0.030)
    assert first.slip_energy_j == 2.0 * (30 - 10)
    assert first.peak_slip_power_w == SPIKE_W
    assert (second.start_s, second.lock_s, second.end_s) == (0.050, None, 0.060)
    assert second.slip_energy_j == 2.0 * (60 - 50)
    assert second.peak_slip_power_w == 60.0  # after its first sample, up to its end
    assert summary.duration_s == pytest.approx(0.099)
    assert summary.peak_temperature_k == 364.0 and summary.final_temperature_k == 364.0
    assert summary.heat_j == 2.0 * 99
    assert summary.final_base_speed_rad_s == 1.0 and summary.final_follower_speed_rad_s == 49.5


def part(series: ClutchSeries, start: int, end: int) -> ClutchSeries:
    return ClutchSeries(*(getattr(series, name)[start:end]
                          for name in ClutchSeries.__dataclass_fields__))


def test_one_block():
    builder = SummaryBuilder()
    builder.add_block(known_run())
    check(builder.summary)


@pytest.mark.parametrize("cut", range(1, TICKS))
def test_two_blocks_split_anywhere(cut):
    series, builder = known_run(), SummaryBuilder()
    builder.add_block(part(series, 0, cut))
    builder.add_block(part(series, cut, TICKS))
    check(builder.summary)


def test_sample_by_sample_read_midway():
    series, builder = known_run(), SummaryBuilder()
    for i in range(TICKS):
        builder.add(Sample(float(series.time_s[i]), 0.0, 0.0, float(series.base_speed_rad_s[i]),
                           float(series.follower_speed_rad_s[i]), 0.0, 0.0, 0.0,
                           float(series.temperature_k[i]), float(series.power_w[i]),
                           float(series.heat_j[i]), bool(series.locked[i]),
                           bool(series.engaged[i]), bool(series.faulted[i]), 0.0))
        if i == 40:  # a read while an engagement is open must not close it
            assert builder.summary.engagements[0].lock_s == 0.030
    check(builder.summary)


def test_an_engagement_open_at_the_end_has_no_end():
    builder = SummaryBuilder()
    builder.add_block(part(known_run(), 0, 25))
    (open_one,) = builder.summary.engagements
    assert open_one.end_s is None and open_one.lock_s is None
    assert open_one.slip_energy_j == 2.0 * (24 - 10) and open_one.peak_slip_power_w == SPIKE_W


def test_a_nan_sample_does_not_hide_the_peaks_of_its_block():
    series = known_run()
    series.power_w[15] = float("nan")  # during the first engagement, before its spike
    series.temperature_k[5] = float("nan")
    builder = SummaryBuilder()
    builder.add_block(series)
    assert builder.summary.engagements[0].peak_slip_power_w == SPIKE_W
    assert builder.summary.peak_temperature_k == 364.0
