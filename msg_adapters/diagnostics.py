"""The node's /diagnostics: clutch state, fault, input health and loop health."""

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

from clutch_sim.run.commands import CommandHealth
from clutch_sim.run.loop_health import LoopHealth
from clutch_sim.run.recording_names import clutch_status_name

# The loop goes WARN when a diagnostics window lost more than this share of its periods. A
# shared VM stops every process for 1-34 ms now and then (bench/stall_probe.py): one such
# stall costs at most 3.4 % of a second at any rate, while a node that cannot keep up loses
# a large share in every window (and falls behind wall time, which is WARN on its own).
LOST_PERIODS_WARN_SHARE = 0.05


def _status(name: str, level: bytes, message: str, values: dict) -> DiagnosticStatus:
    return DiagnosticStatus(level=level, name=name, message=message, hardware_id="clutch_sim",
                            values=[KeyValue(key=k, value=str(v)) for k, v in values.items()])


def _clutch_status(name: str, time_s: float, clutch, stopped_reason: str,
                   actuator=None) -> DiagnosticStatus:
    """A clutch's status from a Sample or a driveline's ClutchSample (the same fields), with
    its actuator model's phase and ground truth (`actuator`: its ActuatorSample, if any)."""
    ok, warn, error = DiagnosticStatus.OK, DiagnosticStatus.WARN, DiagnosticStatus.ERROR
    if stopped_reason:
        level, message = error, stopped_reason
    elif clutch.faulted:
        level, message = warn, "faulted"
    else:
        level, message = ok, "locked" if clutch.locked else "unlocked"
    return _status(name, level, message, {
        "time_s": time_s, "locked": clutch.locked, "engaged": clutch.engaged,
        "faulted": clutch.faulted, "temperature_k": clutch.temperature_k,
        "slip_rad_s": clutch.slip_rad_s, "heat_j": clutch.heat_j,
        **({} if actuator is None else {
            "actuator_phase": actuator.phase, "actuator_position_m": actuator.position_m,
            "actuator_pressure_pa": actuator.pressure_pa,
            "truth.kiss_point_m": actuator.kiss_point_m,
            "truth.kiss_pressure_pa": actuator.kiss_pressure_pa,
            "truth.wear_m": actuator.wear_m})})


def _recording_level(recording_error: str, lost_after_chunk: int, periods: int
                     ) -> tuple[bytes, str]:
    """ERROR once the recording stopped; WARN while the periods lost right after the ticks
    that finished a bag chunk exceed the loop's share of the window's `periods`: the bag's
    writes (the disk) hold the loop up, and the plant goes on."""
    if recording_error:
        return DiagnosticStatus.ERROR, recording_error
    if lost_after_chunk > LOST_PERIODS_WARN_SHARE * periods:
        return DiagnosticStatus.WARN, (
            f"writing the bag holds the loop up (the disk may not keep up): "
            f"{lost_after_chunk} periods lost right after chunk writes in the last {periods}")
    return DiagnosticStatus.OK, "ok"


def _impairments_status(name: str, impairments: list[tuple[str, int, int]]
                        ) -> DiagnosticStatus:
    """WARN throughout an impaired run: what the controller is given is not the plant's
    exact state. Per message link, the messages it dropped and its queue length."""
    values = {}
    for impairment, dropped, queue_length in impairments:
        values[f"{impairment}.dropped"] = dropped
        values[f"{impairment}.queue_length"] = queue_length
    return _status(name, DiagnosticStatus.WARN, "impaired run", values)


def diagnostics_message(node, sample, commands: CommandHealth, loop: LoopHealth, mode: str,
                        stopped_reason: str, recording_error: str,
                        actuators: tuple = (), impairments: list | None = None
                        ) -> DiagnosticArray:
    """`actuators`: each clutch's ActuatorSample (None: ideal), as listed; () for none.
    `impairments`: in an impaired run, (impairment, messages dropped, queue length) of each
    message link, state and command (None: not impaired)."""
    node_path = node.get_fully_qualified_name()
    prefix = f"{node_path}: "
    ok, warn = DiagnosticStatus.OK, DiagnosticStatus.WARN
    # One status per clutch: the single clutch's (no name), each driveline clutch's.
    clutches = ([("", sample)] if not node.clutch_names else
                list(zip(node.clutch_names, sample.clutches, strict=True)))
    actuators = actuators or (None,) * len(clutches)
    statuses = [_clutch_status(clutch_status_name(node_path, name), sample.time_s, clutch,
                               stopped_reason, actuator)
                for (name, clutch), actuator in zip(clutches, actuators, strict=True)]
    rejected = sum(commands.rejected.values())
    if commands.timed_out_now:
        input_level = warn
        input_message = "timed out, using defaults: " + ", ".join(sorted(commands.timed_out_now))
    elif rejected:
        input_level = warn
        input_message = f"{rejected} commands rejected, last {commands.last_rejection}"
    else:
        input_level, input_message = ok, "ok"
    inputs = _status(prefix + "inputs", input_level, input_message, {
        **{f"rejected.{k}": v for k, v in sorted(commands.rejected.items())},
        **{f"timeouts.{k}": v for k, v in sorted(commands.timeouts.items())},
        **({"last_rejected": commands.last_rejection} if rejected else {})})
    window = loop.take_window()
    periods = window.ticks + window.overruns
    losing = periods and window.overruns > LOST_PERIODS_WARN_SHARE * periods
    loop_level = warn if losing or loop.behind_periods else ok
    loop_message = (f"{mode}, {window.overruns} periods lost in the last {periods} "
                    f"({loop.overruns} in all)")
    if loop.behind_periods:
        loop_message += f", simulated time {loop.behind_ms():g} ms behind wall time"
    loop_status = _status(prefix + "loop", loop_level, loop_message, {
                              "mode": mode, "achieved_rate_hz": window.ticks,
                              "overruns_last_window": window.overruns,
                              "ticks": loop.ticks, "overruns": loop.overruns,
                              "late_ticks": loop.late_ticks,
                              "worst_lateness_us": loop.worst_lateness_ns / 1000.0,
                              "behind_wall_time_ms": loop.behind_ms()})
    recording_level = _recording_level(recording_error, window.overruns_after_chunk, periods)
    recording = _status(prefix + "recording", *recording_level, {
                            "overruns_after_chunk_last_window": window.overruns_after_chunk,
                            "overruns_after_chunk": loop.marked_overruns})
    impaired = ([] if impairments is None
                else [_impairments_status(prefix + "impairments", impairments)])
    message = DiagnosticArray(status=[*statuses, inputs, loop_status, recording, *impaired])
    message.header.stamp = node.get_clock().now().to_msg()
    return message
