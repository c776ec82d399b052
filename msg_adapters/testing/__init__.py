"""A test kit for controller teams: the clutch_sim node as a plant under test, started as
its own process on a ROS domain of its own, driven and read through topics and services
(docs/test_kit.md). The pytest plugin msg_adapters.pytest_plugin gives it as
the fixture `clutch_plant`.

    from msg_adapters.testing import SimulatedPlant

    with SimulatedPlant(overrides={"initial.base_speed": 200.0}) as plant:
        plant.publish("normal_force", 1500.0)
        assert plant.step(300).locked
"""

from clutch_sim.run.plant_state import (
    ClutchHistory,
    ClutchState,
    History,
    PlantState,
    ShaftHistory,
    ShaftState,
    SpringHistory,
    SpringState,
)
from msg_adapters.testing.domain_ids import DomainIdsExhausted, lease_domain_id
from msg_adapters.testing.plant import (
    PlantError,
    PlantStopped,
    ServiceRefused,
    SimulatedPlant,
)
from msg_adapters.testing.processes import ManagedProcess, ProcessExited

PlantUnderTest = SimulatedPlant  # the name for it

__all__ = [
    "ClutchHistory",
    "ClutchState",
    "DomainIdsExhausted",
    "History",
    "ManagedProcess",
    "PlantError",
    "PlantState",
    "PlantStopped",
    "PlantUnderTest",
    "ProcessExited",
    "ServiceRefused",
    "ShaftHistory",
    "ShaftState",
    "SimulatedPlant",
    "SpringHistory",
    "SpringState",
    "lease_domain_id",
]
