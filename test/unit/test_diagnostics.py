"""The loop's diagnostics level follows the last window, not the whole run: a stall of the
machine now and then stays OK, a loop that keeps losing periods is WARN."""

import pytest
from diagnostic_msgs.msg import DiagnosticStatus

from clutch_sim.config.parameters import validate
from clutch_sim.run.commands import CommandHealth
from clutch_sim.run.loop_health import LoopHealth
from clutch_sim.run.session import Session
from msg_adapters.diagnostics import diagnostics_message
from support import StubNode

PERIOD_NS = 1_000_000


def statuses(health: LoopHealth, recording_error: str = "") -> dict[str, DiagnosticStatus]:
    """The diagnostics of one window, by the last word of their names."""
    sample = Session(validate({})).last_sample
    message = diagnostics_message(StubNode(), sample, CommandHealth(), health, "realtime", "",
                                  recording_error)
    return {s.name.rsplit(" ", 1)[-1]: s for s in message.status}


def loop_status(health: LoopHealth) -> DiagnosticStatus:
    return statuses(health)["loop"]


def run_window(health: LoopHealth, start_ns: int, lost_periods: int,
               after_chunk: bool = False) -> int:
    """One second of ticks at 1 kHz in which one tick lost `lost_periods` periods, with
    `after_chunk` right after a tick that finished a bag chunk."""
    ticks = 1000 - lost_periods
    for tick in range(ticks):
        lost = lost_periods if tick == 500 else 0
        if after_chunk and tick == 500:
            health.mark_next_tick()  # tick 499 finished a chunk
        start_ns += (1 + lost) * PERIOD_NS
        health.record_tick(start_ns, lost * PERIOD_NS, lost)
    return start_ns


@pytest.mark.parametrize("lost, level", [(0, DiagnosticStatus.OK), (34, DiagnosticStatus.OK),
                                         (50, DiagnosticStatus.OK),
                                         (51, DiagnosticStatus.WARN)])
def test_the_loop_is_warn_only_while_a_window_loses_more_than_five_percent(lost, level):
    health = LoopHealth(PERIOD_NS)
    start_ns = run_window(health, 0, lost)
    status = loop_status(health)
    assert status.level == level
    values = {item.key: item.value for item in status.values}
    assert values["overruns_last_window"] == str(lost) and values["overruns"] == str(lost)
    # The next window without losses is OK again; the run's total stays in the values.
    run_window(health, start_ns, 0)
    status = loop_status(health)
    assert status.level == DiagnosticStatus.OK
    assert {i.key: i.value for i in status.values}["overruns"] == str(lost)


@pytest.mark.parametrize("lost, after_chunk, level", [
    (51, False, DiagnosticStatus.OK),  # the machine, not the bag
    (50, True, DiagnosticStatus.OK), (51, True, DiagnosticStatus.WARN)])
def test_recording_is_warn_while_chunk_writes_hold_the_loop_up(lost, after_chunk, level):
    health = LoopHealth(PERIOD_NS)
    start_ns = run_window(health, 0, lost, after_chunk)
    status = statuses(health)["recording"]
    assert status.level == level
    if level == DiagnosticStatus.WARN:
        assert status.message == ("writing the bag holds the loop up (the disk may not keep "
                                  f"up): {lost} periods lost right after chunk writes in the "
                                  "last 1000")
    values = {item.key: item.value for item in status.values}
    expected = str(lost if after_chunk else 0)
    assert values["overruns_after_chunk_last_window"] == expected
    assert values["overruns_after_chunk"] == expected
    # The next window's writes keep up: OK again, the run's total stays.
    run_window(health, start_ns, 0)
    status = statuses(health)["recording"]
    assert status.level == DiagnosticStatus.OK
    assert {i.key: i.value for i in status.values}["overruns_after_chunk"] == expected


def test_a_stopped_recording_is_error_whatever_the_loop():
    health = LoopHealth(PERIOD_NS)
    run_window(health, 0, 60, after_chunk=True)
    status = statuses(health, "recording to /x stopped: disk full")["recording"]
    assert status.level == DiagnosticStatus.ERROR
    assert status.message == "recording to /x stopped: disk full"



def test_a_clutch_with_an_actuator_model_reports_its_phase_and_ground_truth():
    session = Session(validate({"actuator.model": "hydraulic", "actuator.initial_wear": 2e-4}))
    session.receive("pressure_command", 8.0e5)
    session.tick()
    session.tick(periods=300)  # the 8 bar fill takes about 70 ms
    message = diagnostics_message(StubNode(), session.last_sample, CommandHealth(),
                                  LoopHealth(PERIOD_NS), "lockstep", "", "",
                                  session.last_actuators)
    values = {kv.key: kv.value for kv in message.status[0].values}
    assert values["actuator_phase"] == "in contact"
    # p_kiss = (F0 + k (x_kiss + wear)) / A with the defaults
    assert float(values["truth.kiss_pressure_pa"]) == pytest.approx(
        (100.0 + 2.0e4 * (0.0015 + 2e-4)) / 1e-3, rel=1e-12)
    assert float(values["truth.wear_m"]) == 2e-4
    assert float(values["truth.kiss_point_m"]) == pytest.approx(0.0017, rel=1e-12)
