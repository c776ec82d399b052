"""ROS domain ids never shared with another program's DDS participant: the probe of the
kernel's socket tables (msg_adapters.testing.foreign_participants), the test kit's leases
and the plant they give, and the project's own tests' ids (support.unique_domain_id), each
against a real rclpy participant in a process of its own."""

import socket
import subprocess
import sys

import pytest

from msg_adapters.testing import DomainIdsExhausted, lease_domain_id
from msg_adapters.testing.foreign_participants import domain_in_use, domain_ports
from support import ROOT, child_env, unique_domain_id, worker_domain_ids

# Another program on the machine: one rclpy node, until its stdin closes.
FOREIGN_PROGRAM = """
import sys
import rclpy
rclpy.init()
node = rclpy.create_node("someone_elses_node")
print("up", flush=True)
sys.stdin.read()
"""


@pytest.fixture
def foreign_participant():
    """Factory: start another program's participant on a domain, return once it exists;
    `stop` of what it returns ends it. Every one is killed at the end of the test."""
    started = []

    def start(domain_id: int, discovery_range: str = "SUBNET") -> subprocess.Popen:
        process = subprocess.Popen(
            [sys.executable, "-c", FOREIGN_PROGRAM], cwd=ROOT, stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, text=True,
            env=child_env(domain_id, ROS_AUTOMATIC_DISCOVERY_RANGE=discovery_range))
        started.append(process)
        assert process.stdout.readline() == "up\n"  # its node, and so its participant, exist
        return process

    yield start
    for process in started:
        process.kill()
        process.wait(timeout=10)


def stop(process: subprocess.Popen) -> None:
    process.communicate(timeout=10)  # closes its stdin: it exits, its sockets close
    assert process.returncode == 0


@pytest.mark.parametrize("family, address", [(socket.AF_INET, "127.0.0.1"),
                                             (socket.AF_INET6, "::1")], ids=["udp", "udp6"])
def test_a_socket_of_any_family_on_a_domain_port_puts_the_domain_in_use(family, address):
    lease = lease_domain_id()  # an id of no participant, which no other lease takes meanwhile
    ports = domain_ports(lease.domain_id)
    with socket.socket(family, socket.SOCK_DGRAM) as bound:
        # Like a discovery multicast port: shared, so a trial bind would not notice it.
        bound.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        bound.bind((address, ports[-1]))
        assert domain_in_use(lease.domain_id)
    assert not domain_in_use(lease.domain_id)
    lease.release()


@pytest.mark.parametrize("discovery_range", ["SUBNET", "LOCALHOST"])
def test_a_lease_moves_past_a_foreign_participant_on_the_id_it_would_take(
        tmp_path, foreign_participant, discovery_range):
    # Two ids no plant of this machine starts on meanwhile, leased afresh from tmp_path.
    held = [lease_domain_id(), lease_domain_id()]
    candidates = tuple(lease.domain_id for lease in held)
    lease = lease_domain_id(candidates, tmp_path)
    next_id = lease.domain_id
    lease.release()

    program = foreign_participant(next_id, discovery_range)
    assert domain_in_use(next_id)
    lease = lease_domain_id(candidates, tmp_path)
    assert lease.domain_id == next(i for i in candidates if i != next_id)
    lease.release()
    with pytest.raises(DomainIdsExhausted, match="1 by DDS participants on this machine"):
        lease_domain_id((next_id,), tmp_path)

    stop(program)
    freed = lease_domain_id((next_id,), tmp_path)  # free again once the program is gone
    assert freed.domain_id == next_id
    for lease in [freed, *held]:
        lease.release()


def test_a_clutch_plant_runs_past_a_foreign_participant_on_the_id_it_would_lease(
        clutch_plant, foreign_participant):
    lease = lease_domain_id()  # the id this process would lease next
    next_id = lease.domain_id
    lease.release()
    foreign_participant(next_id)
    plant = clutch_plant()
    assert plant.domain_id != next_id


def test_the_tests_own_ids_move_past_a_foreign_participant(foreign_participant):
    ids = worker_domain_ids()
    upcoming = ids[(ids.index(unique_domain_id()) + 1) % len(ids)]
    foreign_participant(upcoming)
    domain_id = unique_domain_id()
    assert domain_id != upcoming and domain_id in ids
