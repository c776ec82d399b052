"""Loop statistics from known tick times."""

from clutch_sim.run.loop_health import LoopHealth, Window

PERIOD_NS = 1_000_000


def test_period_deviation_percentiles_and_overruns():
    health = LoopHealth(PERIOD_NS)
    start = 0
    deviations_us = [0] * 90 + [50] * 9 + [400]  # 100 periods
    health.record_tick(start, 0, 0)
    for deviation in deviations_us:
        start += PERIOD_NS + deviation * 1000
        health.record_tick(start, deviation * 1000, 0)
    assert health.period_deviation_percentile_us(0.50) == 0
    assert health.period_deviation_percentile_us(0.99) == 50
    assert health.period_deviation_percentile_us(1.0) == 400
    # A tick that lost two whole periods: two overruns in one late tick, and its period
    # (3 ms, 2000 us too long) counted like every other, as a subscriber sees it.
    start += 3 * PERIOD_NS
    health.record_tick(start, 2 * PERIOD_NS, 2)
    statistics = health.statistics()
    assert statistics["overruns"] == 2 and statistics["late_ticks"] == 1
    assert statistics["ticks"] == 102
    assert statistics["worst_lateness_us"] == 2000.0
    assert statistics["period_deviation_max_us"] == 2000
    assert statistics["period_deviation_p99_us"] == 400  # 2 of 101 periods above 50 us
    assert health.take_window() == Window(ticks=102, overruns=2)
    assert health.take_window() == Window(ticks=0, overruns=0)
    assert statistics["behind_wall_time_ms"] == 0.0
    # A plant that could not catch up: simulated time 3 periods behind, then caught up.
    health.record_tick(start + PERIOD_NS, 0, 0, behind_periods=3)
    assert health.statistics()["behind_wall_time_ms"] == 3.0
    health.record_tick(start + 2 * PERIOD_NS, 0, 0)
    assert health.behind_ms() == 0.0


def test_no_periods_yet():
    assert LoopHealth(PERIOD_NS).period_deviation_percentile_us(0.99) == 0


def test_periods_lost_right_after_a_marked_tick_are_counted_apart():
    health = LoopHealth(PERIOD_NS)
    health.record_tick(0, 0, 0)
    health.mark_next_tick()  # e.g. the recording finished a chunk after this tick
    health.record_tick(3 * PERIOD_NS, PERIOD_NS, 1)  # late by one period
    health.record_tick(5 * PERIOD_NS, PERIOD_NS, 1)  # late too, but not marked
    health.mark_next_tick()
    health.record_tick(6 * PERIOD_NS, 0, 0)  # marked, on time
    statistics = health.statistics()
    assert statistics["overruns"] == 2 and statistics["late_ticks"] == 2
    assert statistics["overruns_after_chunk"] == 1
    assert statistics["late_ticks_after_chunk"] == 1
