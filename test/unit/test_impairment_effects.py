"""Issue 25's random streams and per-period effects, each effect alone against its
definition, over 20,000 periods where it is a statistic."""

import math

import numpy as np
import pytest

from clutch_sim.config.impairments import Impairment
from clutch_sim.run.impairment_effects import CommandLink, MessageLink, ValueChain
from clutch_sim.run.impairment_streams import ImpairmentStream

PERIODS = 20_000
PERIOD_S = 0.001


def impairment(**settings) -> Impairment:
    return Impairment(**{"name": "sensor", "topic": "clutch_torque", "field": "data",
                         "seed": 7, **settings})


def draws(seed: int, name: str, periods: int = PERIODS) -> list[tuple[float, float]]:
    stream = ImpairmentStream(seed, name)
    return [(stream.normal(k), stream.uniform(k)) for k in range(periods)]


class FixedUniform:
    """A stand-in stream whose every period's uniform is `uniform`."""

    def __init__(self, uniform: float):
        self._uniform = uniform

    def uniform(self, period: int) -> float:
        return self._uniform


def test_stream_is_the_hand_derived_recipe_on_pcg64_raw_outputs():
    # The first six raw outputs of PCG64(SeedSequence(1, spawn_key=b"speed_sensor")), taken
    # once from numpy 2.4.6 and written down: a change of seeding or bit generator fails here.
    raws = [1749888142044124439, 15238604454369230926, 6653269407955583772,
            15547223978249356977, 6950997133560000133, 5333241289217744068]
    sequence = np.random.SeedSequence(entropy=1, spawn_key=tuple(b"speed_sensor"))
    assert np.random.PCG64(sequence).random_raw(6).tolist() == raws
    uniforms = [float(raw >> 11) / 9007199254740992.0 for raw in raws]  # 2**53
    # (normal, uniform) per period: sqrt(-2 ln(1 - u0)) cos(2 pi u1), u2; the normals
    # evaluated by hand from those uniforms and written down, so a change of transform fails.
    expected = [(0.20540356685641697, uniforms[2]), (-1.375690910874271, uniforms[5])]
    assert uniforms[2] == 0.36067445731183945 and uniforms[5] == 0.28911558960796346
    assert math.isclose(math.sqrt(-2 * math.log(1 - uniforms[0])) * math.cos(
        2 * math.pi * uniforms[1]), expected[0][0], rel_tol=1e-15)
    assert draws(1, "speed_sensor", 2) == expected


def test_stream_takes_three_raw_outputs_every_period_across_its_blocks():
    sequence = np.random.SeedSequence(entropy=5, spawn_key=tuple(b"force_link"))
    raws = np.random.PCG64(sequence).random_raw(3 * 1000).tolist()
    assert [uniform for _, uniform in draws(5, "force_link", 1000)] == [
        (raw >> 11) * 2.0**-53 for raw in raws[2::3]]


def test_stream_looked_up_in_some_periods_only_gives_those_periods_draws():
    every = draws(5, "force_link", 2000)
    stream = ImpairmentStream(5, "force_link")
    # Periods skipped within a block, across a block, and past several blocks.
    for k in (0, 3, 4, 250, 600, 601, 1999):
        assert (stream.normal(k), stream.uniform(k)) == every[k]
    with pytest.raises(ValueError, match=r"'force_link': period 1000 is before period 1999"):
        stream.uniform(1000)


def test_noise_has_its_standard_deviation_and_no_mean():
    noise_std = 0.5
    chain = ValueChain(impairment(noise_std=noise_std))
    errors = np.array([chain.impair(k, k * PERIOD_S, 3.0, normal) - 3.0
                       for k, (normal, _) in enumerate(draws(1, "speed_sensor"))])
    assert abs(errors.std() / noise_std - 1.0) < 0.03
    assert abs(errors.mean()) < 3 * noise_std / math.sqrt(PERIODS)


def test_bias_is_added_exactly():
    chain = ValueChain(impairment(bias=0.2))
    exact = [k * 0.37 - 100.0 for k in range(1000)]
    assert [chain.impair(k, k * PERIOD_S, x, 1.5) for k, x in enumerate(exact)] == [
        x + 0.2 for x in exact]


def test_quantization_rounds_to_the_nearest_step_ties_to_even():
    step = 2 * math.pi / 60  # 1 rpm in rad/s
    chain = ValueChain(impairment(quantization=step))
    rng = np.random.default_rng(3)
    for k, x in enumerate(rng.uniform(-300.0, 300.0, PERIODS).tolist()):
        value = chain.impair(k, k * PERIOD_S, x, 0.0)
        steps = math.floor(x / step + 0.5)  # the nearest step; no ties among random floats
        assert value == steps * step
    halves = ValueChain(impairment(quantization=0.5))
    # x / q = 0.5, 1.5, 2.5, 3.5, -2.5: to the even step.
    ties = [0.25, 0.75, 1.25, 1.75, -1.25]
    assert [halves.impair(k, 0.0, x, 0.0) for k, x in enumerate(ties)] == [
        0.0, 1.0, 1.0, 2.0, -1.0]


def test_hold_updates_every_n_periods_and_restarts_its_count_at_reset():
    chain = ValueChain(impairment(hold_periods=10))
    held = [chain.impair(k, k * PERIOD_S, float(k), 0.0) for k in range(PERIODS)]
    assert held == [float(k - k % 10) for k in range(PERIODS)]
    chain = ValueChain(impairment(hold_periods=10))
    before = [chain.impair(k, k * PERIOD_S, float(k), 0.0) for k in range(26)]
    chain.reset(25 * PERIOD_S)
    after = [chain.impair(k, k * PERIOD_S, float(k), 0.0) for k in range(26, 50)]
    assert before[-1] == 20.0
    assert after == [26.0] * 10 + [36.0] * 10 + [46.0] * 4


def test_stuck_sensor_keeps_the_value_of_the_period_it_fires_until_reset():
    chain = ValueChain(impairment(bias=1.0, stuck_at_s=0.5))
    values = [chain.impair(k, k / 1000, float(k), 0.0) for k in range(700)]
    assert values == [k + 1.0 for k in range(500)] + [501.0] * 200 and chain.is_stuck
    # A live change of another setting or of stuck_at_s does not unstick it.
    chain.update(impairment(bias=2.0, stuck_at_s=0.9))
    assert chain.impair(700, 0.7, 700.0, 0.0) == 501.0
    chain.reset(0.7)  # 0.9 is later than now: it fires again; 0.5 has fired
    values = [chain.impair(k, k / 1000, float(k), 0.0) for k in range(701, 1000)]
    assert values == [k + 2.0 for k in range(701, 900)] + [902.0] * 100
    chain.reset(1.0)
    chain.update(impairment(bias=3.0, stuck_at_s=0.9))  # no change of stuck_at_s: no re-arming
    assert [chain.impair(k, k / 1000, float(k), 0.0) for k in (1001, 1002)] == [1004.0, 1005.0]
    assert not chain.is_stuck


def test_stuck_at_fires_at_a_period_time_a_rounding_short_of_it():
    chain = ValueChain(impairment(stuck_at_s=0.3))
    time_s = 0.0
    for k in range(400):
        value = chain.impair(k, time_s, float(k), 0.0)
        time_s = math.fsum([time_s, PERIOD_S]) - 1e-15  # 0.3 reached as 0.29999999999999...
    assert value == 300.0


def test_bool_field_sticks_and_stays_bool():
    chain = ValueChain(impairment(topic="engaged", stuck_at_s=0.002))
    values = [chain.impair(k, k * PERIOD_S, k % 2 == 1, 0.7) for k in range(6)]
    assert values == [False, True, False, False, False, False]
    assert all(type(value) is bool for value in values)


def test_no_effect_keeps_the_bits_and_nothing_non_finite_comes_out():
    assert math.copysign(1.0, ValueChain(impairment()).impair(0, 0.0, -0.0, 2.0)) == -1.0
    chain = ValueChain(impairment(bias=1e308))
    assert chain.impair(0, 0.0, 1e308, 0.0) == 0.0  # overflow before any finite value
    assert chain.impair(1, PERIOD_S, 1.0, 0.0) == 1.0 + 1e308
    assert chain.impair(2, 2 * PERIOD_S, 1e308, 0.0) == 1.0 + 1e308
    fine = ValueChain(impairment(quantization=1e-12))
    assert fine.impair(0, 0.0, 1e308, 0.0) == 1e308  # x / q overflows: left unquantised


def test_fixed_settings_cannot_change_live():
    for link in (ValueChain(impairment(delay_periods=2)), MessageLink(impairment(
            delay_periods=2)), CommandLink(impairment(delay_periods=2))):
        with pytest.raises(ValueError, match=r"'sensor': seed, delay_periods cannot change"):
            link.update(impairment(seed=8, delay_periods=3))


def test_drop_rate_within_a_four_sigma_binomial_band_decided_by_the_uniform():
    drop_rate = 0.1
    link = MessageLink(impairment(field="", drop_rate=drop_rate))
    period_draws, stream = draws(3, "force_link"), ImpairmentStream(3, "force_link")
    published = [link.send(k, stream, k) for k in range(PERIODS)]
    assert published == [None if uniform < drop_rate else k
                         for k, (_, uniform) in enumerate(period_draws)]
    expected = PERIODS * drop_rate
    assert abs(link.dropped_count - expected) <= 4 * math.sqrt(expected * (1 - drop_rate))


def test_delay_in_periods_from_a_queue_full_of_the_first_sample():
    link = MessageLink(impairment(field="", delay_periods=3, drop_rate=0.2))
    period_draws, stream = draws(4, "torque_estimate", 1000), ImpairmentStream(4, "torque_estimate")
    published = [link.send(k + 100, stream, k) for k in range(1000)]
    dropped = [uniform < 0.2 for _, uniform in period_draws]
    assert published == [100] * 3 + [None if dropped[k - 3] else k + 97 for k in range(3, 1000)]
    assert link.queue_length == 3
    link.reset()  # refills with the next sample
    assert [link.send(sample, FixedUniform(0.5), 1000 + k)
            for k, sample in enumerate(("a", "b", "c", "d", "e"))] == [
        "a", "a", "a", "a", "b"]


def test_command_link_fed_a_ramp_every_period_against_its_closed_form():
    delay_periods, drop_rate = 2, 0.05
    link = CommandLink(impairment(field="", delay_periods=delay_periods, drop_rate=drop_rate))
    uniforms = [uniform for _, uniform in draws(9, "force_link")]
    stream = ImpairmentStream(9, "force_link")
    applied = []
    for k, uniform in enumerate(uniforms):
        assert link.receive(float(k), stream, k) == (uniform < drop_rate)
        applied.append(link.due(k))
    assert applied == [[] if k < delay_periods or uniforms[k - delay_periods] < drop_rate
                       else [float(k - delay_periods)] for k in range(PERIODS)]
    assert link.dropped_count == sum(uniform < drop_rate for uniform in uniforms)
    link.receive(1.0, FixedUniform(1.0), PERIODS)
    link.reset()
    assert link.queue_length == 0 and link.due(PERIODS + 10) == []


def test_commands_received_in_one_period_keep_their_order():
    link = CommandLink(impairment(field="", delay_periods=1))
    for value in (1.0, 2.0):
        link.receive(value, FixedUniform(0.5), 5)
    assert link.due(5) == [] and link.due(6) == [1.0, 2.0]


def test_streams_are_independent_and_do_not_depend_on_the_settings():
    alone = draws(1, "speed_sensor", 1000)
    first, second = ImpairmentStream(1, "speed_sensor"), ImpairmentStream(2, "torque_estimate")
    interleaved = []
    for k in range(1000):
        second.normal(k), second.uniform(k)
        interleaved.append((first.normal(k), first.uniform(k)))
    assert interleaved == alone
    # A live change of noise_std scales the same draws: nothing shifts.
    chain = ValueChain(impairment(noise_std=0.5))
    values = []
    for k, (normal, _) in enumerate(alone):
        if k == 500:
            chain.update(impairment(noise_std=2.0))
        values.append(chain.impair(k, k * PERIOD_S, 0.0, normal))
    assert values == [(0.5 if k < 500 else 2.0) * normal for k, (normal, _) in enumerate(alone)]


def test_equal_seeds_on_two_names_give_uncorrelated_noise():
    normals = [np.array([normal for normal, _ in draws(1, name)])
               for name in ("speed_sensor", "torque_estimate")]
    assert not np.array_equal(*normals)
    assert abs(np.corrcoef(*normals)[0, 1]) < 4 / math.sqrt(PERIODS)


def test_a_seed_outside_the_recipe_is_refused_by_name():
    with pytest.raises(ValueError, match=r"impairment 'speed_sensor': seed -1 is not in"):
        ImpairmentStream(-1, "speed_sensor")
