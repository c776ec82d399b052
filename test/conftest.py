"""Fixtures shared by every test: the CLI as a process, and lockstep nodes with a
controller-like client. Paths and process helpers live in support.py."""

import os

import pytest

from support import ROOT, NodeProcess, run_cli, unique_domain_id

# Prompt acknowledgements for the commands this process publishes and waits for (before any
# participant exists); node processes get their own environment without it (support.py).
os.environ.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE",
                      str(ROOT / "msg_adapters" / "fastdds_prompt_acks.xml"))


@pytest.fixture
def cli():
    return run_cli


@pytest.fixture
def lockstep_node():
    """Factory: start a lockstep node in namespace /clutch with extra ROS args, return a
    ready Controller. Everything is stopped at the end of the test."""
    from node_harness import Controller

    started = []

    def start(*ros_args: str, namespace: str = "/clutch", mode: str = "lockstep",
              file_size_limit_bytes: int | None = None, state_topics: dict | None = None,
              services: tuple[str, ...] = ()):
        domain_id = unique_domain_id()
        process = NodeProcess(domain_id, ["-r", f"__ns:={namespace}", "-p",
                                          f"sim.mode:={mode}", *ros_args],
                              file_size_limit_bytes)
        controller = Controller(domain_id, namespace, state_topics=state_topics,
                                services=services)
        started.append((process, controller))
        controller.wait_ready(process)
        return controller, process

    yield start
    for process, controller in started:
        controller.close()
        process.stop()
