"""The node's impaired messages (msg_adapters.messages.impaired_states: value effects written
into the encoded bytes, links queueing bytes) against the values the headless run computes
for the same ticks (clutch_sim.run.impairment_run.StateImpairments.period), decoded by rclpy:
every kind of field of the single clutch, an actuator model and a driveline with springs."""

import pytest
from diagnostic_msgs.msg import DiagnosticArray
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import JointState, Temperature
from std_msgs.msg import Bool, Float64

from clutch_sim.config.params_file import load_params
from clutch_sim.run.commands import command_defaults
from clutch_sim.run.impairment_run import JOINT_FIELD_SIGNALS, StateImpairments, signal_of
from clutch_sim.run.session import Session
from clutch_sim.sim_time import to_ns
from msg_adapters.messages.impaired_states import ImpairedStates
from msg_adapters.messages.state_messages import StateEncoder
from support import CONFIG

PERIODS = 60


def impairment(name: str, topic: str, field: str = "", joint: str = "", **effects) -> dict:
    values = {f"impairments.{name}.topic": topic, f"impairments.{name}.seed": len(name)}
    if field:
        values[f"impairments.{name}.field"] = field
    if joint:
        values[f"impairments.{name}.joint"] = joint
    values.update({f"impairments.{name}.{key}": value for key, value in effects.items()})
    return values


def section(*impairments: tuple[str, dict]) -> dict:
    values = {"impairments.names": [name for name, _ in impairments]}
    for _, impaired in impairments:
        values.update(impaired)
    return values


SINGLE = section(
    ("speed", impairment("speed", "joint_states", "velocity", "follower_shaft", bias=0.2,
                         noise_std=0.5, quantization=0.1)),
    ("angle", impairment("angle", "joint_states", "position", "base_shaft", hold_periods=4)),
    ("effort", impairment("effort", "joint_states", "effort", "base_shaft", noise_std=1.0)),
    ("joints", impairment("joints", "joint_states", delay=0.003, drop_rate=0.2)),
    ("heat", impairment("heat", "temperature", "temperature", noise_std=0.3, stuck_at=0.03,
                        drop_rate=0.3)),
    ("lock", impairment("lock", "locked", "data", stuck_at=0.02)),
    ("torque", impairment("torque", "clutch_torque", "data", hold_periods=5, delay=0.004)),
    ("slip", impairment("slip", "slip", drop_rate=0.5)),
)
HYDRAULIC = section(
    ("pressure", impairment("pressure", "actuator_pressure", "data", noise_std=1000.0,
                            delay=0.002)),
    ("travel", impairment("travel", "actuator_position", "data", quantization=1e-4)))
DRIVELINE = section(
    ("engine", impairment("engine", "joint_states", "velocity", "engine", noise_std=0.5)),
    ("wheel", impairment("wheel", "joint_states", "effort", "wheel", bias=3.0)),
    ("joints", impairment("joints", "joint_states", delay=0.002)),
    ("c_heat", impairment("c_heat", "c/temperature", "temperature", noise_std=0.2,
                           drop_rate=0.25)),
    ("twist", impairment("twist", "halfshaft/twist", "data", noise_std=1e-4, delay=0.003)),
)
CASES = {"single": (None, SINGLE), "hydraulic": ("actuators/hydraulic_wet_clutch.yaml",
                                                 HYDRAULIC),
         "driveline": ("drivelines/launch_shuffle.yaml", DRIVELINE)}


def decoded(role: str, data: bytes):
    topic = role.rpartition("/")[2]
    kind = {"joint_states": JointState, "temperature": Temperature,
            "locked": Bool, "engaged": Bool, "faulted": Bool}.get(topic, Float64)
    return deserialize_message(data, kind)


def stamp_ns(message) -> int:
    return message.header.stamp.sec * 10**9 + message.header.stamp.nanosec


def value_of(message, item, joint_names: tuple[str, ...]) -> float:
    if isinstance(message, JointState):
        return getattr(message, item.field)[joint_names.index(item.joint)]
    if isinstance(message, Temperature):
        return message.temperature
    return message.data


@pytest.mark.parametrize("case", CASES)
def test_the_messages_carry_the_values_the_headless_run_publishes(case):
    params_file, impaired = CASES[case]
    params = load_params(None if params_file is None else CONFIG / params_file,
                         {**({"initial.base_speed": 150.0} if params_file is None else {}),
                          **impaired})
    encoder = StateEncoder(params, "clutch_sim")
    messages, values = ImpairedStates(params, encoder), StateImpairments(params)
    session = Session(params)
    commands = list(command_defaults(params).items())
    joint_names = encoder._joint_encoder.names
    seen_drops = set()
    for period in range(PERIODS):
        if period == 1:  # something that moves the plant
            for command, default in commands[:2]:
                session.receive(command, default + 300.0)
        tick = session.tick()
        states = encoder.encode(tick.sample, tick.actuator_speeds_m_s, tick.actuators)
        exact = dict(states)
        published = messages.period(tick, states, with_truth=True)
        expected = values.period(tick)
        # Each delayed or dropping topic's exact message of the period, as encoded; no other.
        linked = {item.topic for item in params.impairments.items if item.has_message_effects}
        copies = {role.removeprefix("truth/states/"): data for role, data in published.items()
                  if role.startswith("truth/states/")}
        assert copies == {topic: exact[topic] for topic in linked}
        dropped = {s.name: s.hardware_id
                   for s in deserialize_message(published["impairments/dropped"],
                                                DiagnosticArray).status}
        assert set(dropped) == values.dropped_topics
        seen_drops |= set(dropped)
        assert {topic for topic in dropped if topic in published} == set()
        for item in params.impairments.items:
            if item.topic in dropped:
                if item.has_message_effects:  # the one dropping it
                    assert dropped[item.topic] == item.name
                continue
            message = decoded(item.topic, published[item.topic])
            if item.field:
                signal = signal_of(params, item)
                assert value_of(message, item, joint_names) == expected[signal].value, signal
                truth = deserialize_message(published[f"truth/impairments/{item.name}"],
                                            Float64).data
                assert truth == expected[signal].exact
                if isinstance(message, Temperature):
                    assert message.variance == item.noise_std ** 2
            if item.delay_periods and hasattr(message, "header"):
                assert stamp_ns(message) == values.stamps_ns[item.topic]
                assert stamp_ns(message) == to_ns(max(0, period - item.delay_periods) * 1e-3)
        joints = [item for item in params.impairments.items
                  if item.topic == "joint_states" and not item.field]
        if joints and "joint_states" not in dropped:  # a delayed message: all its fields
            message = decoded("joint_states", published["joint_states"])
            shafts = [name for name in joint_names if name in message.name]
            for field, suffix in JOINT_FIELD_SIGNALS.items():
                for index, shaft in enumerate(shafts):
                    signal = (f"{shaft}.{suffix}" if params.driveline is not None
                              else f"{('base', 'follower')[index]}_{suffix}")
                    if signal in expected:
                        assert getattr(message, field)[index] == expected[signal].value
    dropping = {item.topic for item in params.impairments.items if item.drop_rate}
    assert seen_drops == dropping  # each dropping topic dropped in 60 periods


def test_an_unimpaired_topic_keeps_its_bytes():
    params = load_params(None, {"initial.base_speed": 150.0, **SINGLE})
    encoder = StateEncoder(params, "clutch_sim")
    session = Session(params)
    impaired = ImpairedStates(params, encoder)
    for _ in range(5):
        tick = session.tick()
        exact = encoder.encode(tick.sample, tick.actuator_speeds_m_s, tick.actuators)
        published = impaired.period(tick, dict(exact), with_truth=False)
        for role in ("power", "engaged", "faulted", "applied_normal_force", "shift_position"):
            assert published[role] == exact[role]
        assert not any(role.startswith("truth/") for role in published)
