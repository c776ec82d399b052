"""`clutch-sim sweep --scheduler tcp://HOST:PORT`: a sweep on a Dask cluster of `dask
scheduler` and `dask worker` processes gives the process pool's results.csv byte for byte,
even when a worker is killed in the middle of a run; a cluster that cannot run the sweep is
one line and exit 2 before any run."""

import contextlib
import csv
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from distributed import Client

from support import ROOT, child_env, run_cli

DASK = str(Path(sys.executable).parent / "dask")
START_TIMEOUT_S = 30.0
SWEEP_TIMEOUT_S = 60.0

# The example engagement controller, made slower in the workers that are told to be: a
# worker with SWEEP_TEST_HANG_DIR marks its pid there and hangs in its first run (until the
# test kills it), one with SWEEP_TEST_SLEEP_S sleeps that long per run. The sweep command
# itself (which makes the controller once to check the spec) has neither.
SLOW_CONTROLLER = """\
import os
import time
from pathlib import Path

from clutch_sim.control.closed_loop import engagement_controller


def slow_engagement_controller(params, controller_params):
    hang_dir = os.environ.get("SWEEP_TEST_HANG_DIR")
    if hang_dir:
        (Path(hang_dir) / str(os.getpid())).touch()
        time.sleep(60.0)
    time.sleep(float(os.environ.get("SWEEP_TEST_SLEEP_S", "0")))
    return engagement_controller(params, controller_params)
"""
CONTROLLER = "slow_controller:slow_engagement_controller"
SCENARIO = "duration: 0.3\ninitial: {base_speed: 200.0}\n"
SPEC = f"""\
params: {ROOT / 'config' / 'cone_clutch.yaml'}
scenario: scenario.yaml
controller: {CONTROLLER}
controller_params: {{engagement_time_s: 0.2}}
runs: 4
seed: 11
vary:
  thermal.initial_temperature: {{grid: [253.15, 300.0]}}
  friction.kinetic_coefficient: {{uniform: [0.25, 0.35]}}
  controller.engagement_time_s: {{uniform: [0.15, 0.25]}}
metrics: [lock_time, heat, peak_temperature, final_speeds, stopped]
"""
RUNS = 8  # 4 samples in each of 2 grid cells


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """The spec's directory (the spec, its scenario, the controller's module) and the
    reference table: the sweep on the process pool with one worker."""
    directory = tmp_path_factory.mktemp("sweep")
    (directory / "slow_controller.py").write_text(SLOW_CONTROLLER)
    (directory / "scenario.yaml").write_text(SCENARIO)
    (directory / "spec.yaml").write_text(SPEC)
    reference = run_sweep(directory, directory / "pool-1", "--workers", "1")
    return directory, reference


def run_sweep(directory: Path, out: Path, *engine: str) -> bytes:
    """results.csv of the sweep run into `out` (the test fails if the sweep does)."""
    result = run_cli("sweep", str(directory / "spec.yaml"), "--out", str(out), "--quiet",
                     *engine, timeout_s=SWEEP_TIMEOUT_S, env=module_path(directory))
    assert result.returncode == 0, result.stderr
    return (out / "results.csv").read_bytes()


def module_path(directory: Path) -> dict:
    """The environment entry that makes the controller's module importable."""
    return {"PYTHONPATH": f"{ROOT}{os.pathsep}{directory}"}


class DaskCluster:
    """A `dask scheduler` on a port of its choosing and the `dask worker` processes a test
    adds (one thread, no nanny: the process is the worker), stopped when it ends."""

    def __init__(self, directory: Path):
        self.directory = directory
        self.scheduler_file = directory / "scheduler.json"
        self.scheduler = self.start(DASK, "scheduler", "--host", "127.0.0.1", "--port", "0",
                                    "--no-dashboard", "--scheduler-file",
                                    str(self.scheduler_file))
        self.workers: list[subprocess.Popen] = []
        deadline = time.monotonic() + START_TIMEOUT_S
        while not self.scheduler_file.exists():
            assert time.monotonic() < deadline, "the Dask scheduler did not start"
            time.sleep(0.1)
        self.address = json.loads(self.scheduler_file.read_text())["address"]
        self.client = Client(self.address, set_as_default=False, timeout=START_TIMEOUT_S)

    def start(self, *command: str, env: dict | None = None) -> subprocess.Popen:
        return subprocess.Popen(command, cwd=self.directory, stdout=subprocess.DEVNULL,
                                stderr=subprocess.DEVNULL, env=child_env(**(env or {})))

    def add_worker(self, env: dict) -> subprocess.Popen:
        worker = self.start(DASK, "worker", "--scheduler-file", str(self.scheduler_file),
                            "--nthreads", "1", "--no-nanny", "--no-dashboard",
                            "--local-directory", str(self.directory / "scratch"), env=env)
        self.workers.append(worker)
        return worker

    def wait_for_workers(self, count: int) -> None:
        """Until exactly `count` workers are connected."""
        deadline = time.monotonic() + START_TIMEOUT_S
        while len(self.client.scheduler_info(n_workers=-1)["workers"]) != count:
            assert time.monotonic() < deadline, f"the cluster did not reach {count} workers"
            time.sleep(0.1)

    def stop_workers(self) -> None:
        for worker in self.workers:
            stop(worker)
        self.workers.clear()
        self.wait_for_workers(0)

    def stop(self) -> None:
        self.client.close()
        stop(self.scheduler)


def stop(process: subprocess.Popen) -> None:
    process.terminate()
    try:
        process.wait(timeout=10)
    except subprocess.TimeoutExpired:
        process.kill()
        process.wait(timeout=5)


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    """One scheduler for the module (starting one costs seconds); each test its workers."""
    started = DaskCluster(tmp_path_factory.mktemp("dask"))
    yield started
    started.stop_workers()
    started.stop()


@pytest.fixture
def cluster(scheduler):
    """The scheduler with no worker yet; the test's workers are stopped at its end."""
    scheduler.wait_for_workers(0)
    yield scheduler
    scheduler.stop_workers()


def test_a_sweep_on_two_dask_workers_gives_the_pools_table(sweep, cluster, tmp_path):
    directory, reference = sweep
    for _ in range(2):
        cluster.add_worker(module_path(directory))
    cluster.wait_for_workers(2)
    on_dask = run_sweep(directory, tmp_path / "dask", "--scheduler", cluster.address)
    on_two = run_sweep(directory, tmp_path / "pool-2", "--workers", "2")
    assert on_dask == reference
    assert on_two == reference
    # The reference is a table of real runs, not of failures or empty cells.
    rows = list(csv.DictReader(reference.decode().splitlines()))
    assert [int(row["index"]) for row in rows] == list(range(RUNS))
    assert [row["failure"] for row in rows] == [""] * RUNS
    assert all(float(row["lock_time"]) > 0.0 for row in rows)
    assert len({row["friction.kinetic_coefficient"] for row in rows}) == RUNS


def test_a_dask_worker_killed_mid_run_is_retried_and_the_table_is_complete(sweep, cluster,
                                                                          tmp_path):
    directory, reference = sweep
    hang_dir = tmp_path / "hanging"
    hang_dir.mkdir()
    victim = cluster.add_worker({**module_path(directory), "SWEEP_TEST_HANG_DIR": str(hang_dir)})
    # The other worker's runs take a while: the victim gets a run of its own to hang in.
    cluster.add_worker({**module_path(directory), "SWEEP_TEST_SLEEP_S": "0.2"})
    cluster.wait_for_workers(2)
    out = tmp_path / "dask"
    with subprocess.Popen(
            [sys.executable, "-m", "msg_adapters.cli", "sweep", str(directory / "spec.yaml"),
             "--out", str(out), "--quiet", "--scheduler", cluster.address],
            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
            env=child_env(**module_path(directory))) as sweep_process:
        try:
            deadline = time.monotonic() + SWEEP_TIMEOUT_S
            while not (hang_dir / str(victim.pid)).exists():
                assert time.monotonic() < deadline, "no run started on the victim worker"
                assert sweep_process.poll() is None, sweep_process.communicate()
                time.sleep(0.05)
            victim.send_signal(signal.SIGKILL)  # in the middle of its run
            stdout, stderr = sweep_process.communicate(timeout=SWEEP_TIMEOUT_S)
        finally:
            with contextlib.suppress(ProcessLookupError):
                sweep_process.kill()
    assert victim.wait(timeout=5) == -signal.SIGKILL
    assert sweep_process.returncode == 0, stderr
    assert f"runs                {RUNS} ({RUNS} run now), 0 failed" in stdout
    assert (out / "results.csv").read_bytes() == reference


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def refusal(directory: Path, out: Path, address: str, env: dict) -> str:
    """The sweep's one line of error on `address` (exit 2, no row written)."""
    result = run_cli("sweep", str(directory / "spec.yaml"), "--out", str(out), "--quiet",
                     "--scheduler", address, timeout_s=SWEEP_TIMEOUT_S,
                     env={**module_path(directory), **env})
    assert result.returncode == 2, result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    table = out / "results.csv"
    assert not table.exists() or len(table.read_text().splitlines()) == 1  # no row
    return lines[0]


def test_an_unreachable_scheduler_is_one_line_and_exit_2(sweep, tmp_path):
    directory, _ = sweep
    address = f"tcp://127.0.0.1:{free_port()}"
    line = refusal(directory, tmp_path / "out", address,
                   {"DASK_DISTRIBUTED__COMM__TIMEOUTS__CONNECT": "1s"})
    assert line.startswith(f"clutch-sim sweep: error: cannot reach the Dask scheduler at "
                           f"{address}: ")


def test_a_cluster_without_workers_or_the_controller_is_refused_by_name(sweep, cluster,
                                                                       tmp_path):
    directory, _ = sweep
    line = refusal(directory, tmp_path / "none", cluster.address,
                   {"DASK_CLUTCH_SIM__FIRST_WORKER_WAIT": "1s"})
    assert line == (f"clutch-sim sweep: error: the Dask scheduler at {cluster.address} has no "
                    f"worker (none joined in 1s): start `dask worker {cluster.address}` on the "
                    "hosts")
    cluster.add_worker({})  # the repository alone: no controller module there
    cluster.wait_for_workers(1)
    line = refusal(directory, tmp_path / "no-controller", cluster.address, {})
    assert line.startswith(f"clutch-sim sweep: error: the cluster at {cluster.address} cannot "
                           "run this sweep: worker tcp://127.0.0.1:")
    assert (f"controller {CONTROLLER}: cannot import slow_controller" in line
            and line.endswith("(on the worker)"))
