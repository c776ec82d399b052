"""A sweep's runs on a Dask distributed cluster, through the engine's own mechanisms: the spec
scattered to the workers once, one task per run (submitted in one batch), results taken as
they complete. A worker that dies mid-run is the scheduler's to handle: it runs the task
again elsewhere, up to its `distributed.scheduler.allowed-failures`, then gives up with
KilledWorker; a run it gives up on is a failed row, never the end of the sweep.

A run's timeout is checked between ticks, by the run itself: a Dask worker cannot kill a
task, so a run stuck inside one tick holds its worker thread (the process pool kills it).

`distributed` is the optional extra `cluster`: this module is imported only for a sweep
that uses it."""

import hashlib
import uuid
from pathlib import Path

import dask.config
import numpy
from dask.utils import parse_timedelta
from distributed import Client, KilledWorker, WorkerPlugin, as_completed

import clutch_sim
from clutch_sim.run.controller_loop import ControllerError, load_controller
from clutch_sim.run.headless import settle_heap
from clutch_sim.sweep.runner import WORKER_DIED, RunResult, run_one, worker_error
from clutch_sim.sweep.sampling import run_values

# An exception the task raises itself (run_one turns a run's own failures into results, so
# this is the worker's trouble: memory, a lost file system) gets this many more tries.
RETRIES_ON_ERROR = 2
# How long a scheduler whose workers are still starting (an adaptive Slurm or Kubernetes
# deployment starts them on demand) gets to show the first one: Dask configuration, so
# DASK_CLUTCH_SIM__FIRST_WORKER_WAIT=5min or a dask config file sets it.
FIRST_WORKER_WAIT_KEY = "clutch-sim.first-worker-wait"
FIRST_WORKER_WAIT_DEFAULT = "60s"
TASK_PREFIX = "clutch-sim-run"
PLUGIN_NAME = "clutch-sim-settle-heap"


class ClusterError(OSError):
    """The cluster cannot run the sweep (no scheduler there, no workers, workers without what
    the runs need). An OSError: the cluster is the environment the command runs in, which the
    CLI reports in one line."""


class SettleHeap(WorkerPlugin):
    """Each worker, once it has loaded clutch_sim, settles its heap as the pool's workers do
    (a third of the run time otherwise goes to garbage collections of the whole heap)."""

    def setup(self, worker) -> None:
        settle_heap()


def run_on_cluster(spec, indices, address: str, on_result) -> None:
    """Run `spec`'s runs `indices` on the cluster whose scheduler is at `address`, giving each
    RunResult to `on_result` as it comes (in any order). Refuses, before any run, a cluster
    whose workers lack this machine's clutch_sim, numpy or controller module. The spec, with
    the parameter set and the scenario it holds, is scattered to them once: they read no file."""
    indices = list(indices)
    if not indices:  # a completed sweep resumed: nothing for the cluster
        return
    with _connect(address) as client:
        _check_workers(client, spec, address)
        client.register_plugin(SettleHeap(), name=PLUGIN_NAME)
        spec_future = client.scatter(spec, broadcast=True, hash=False)
        # Keys of this sweep alone: a resubmission, or another sweep on the same cluster,
        # never takes over a result that is not its own.
        sweep_key = f"{TASK_PREFIX}-{uuid.uuid4().hex}"
        futures = client.map(run_one, [spec_future] * len(indices), indices,
                             key=[(sweep_key, index) for index in indices],
                             retries=RETRIES_ON_ERROR)
        pending = dict(zip(futures, indices, strict=True))
        del futures  # each result is released once taken: `pending` holds the rest
        for future in as_completed(list(pending), loop=client.loop):
            on_result(_result(spec, pending.pop(future), future))


def _connect(address: str) -> Client:
    try:
        return Client(address, set_as_default=False)
    except (OSError, ValueError, TypeError) as error:
        raise ClusterError(f"cannot reach the Dask scheduler at {address}: {error}") from None


def _result(spec, index: int, future) -> RunResult:
    """The run's result, or its failed row when the cluster gave up on it. The failure names
    no worker: the table is the same whichever worker ran what."""
    if future.status == "finished":
        return future.result()
    if future.status == "cancelled":  # the scheduler restarted or was lost: no run is safe
        raise ClusterError(f"the cluster cancelled run {index} (its scheduler restarted or "
                           "was lost); --resume runs the rest")
    error = future.exception()
    if isinstance(error, KilledWorker):
        failure = WORKER_DIED  # on each of its allowed_failures + 1 tries
    else:  # the task raised on each of its RETRIES_ON_ERROR + 1 tries
        failure = worker_error(error)
    return RunResult(index=index, values=run_values(spec, index), failure=failure)


def _check_workers(client: Client, spec, address: str) -> None:
    """Every worker there now has what the runs need, the same as this machine's."""
    wait = dask.config.get(FIRST_WORKER_WAIT_KEY, default=FIRST_WORKER_WAIT_DEFAULT)
    try:
        client.wait_for_workers(1, timeout=parse_timedelta(wait))
    except TimeoutError:
        raise ClusterError(f"the Dask scheduler at {address} has no worker (none joined in "
                           f"{wait}): start `dask worker {address}` on the hosts") from None
    expected = environment_report("")
    reports = client.run(environment_report, spec.controller, on_error="return")
    problems = [f"worker {worker}: {problem}" for worker, report in sorted(reports.items())
                for problem in _differences(expected, report)]
    if problems:
        raise ClusterError(f"the cluster at {address} cannot run this sweep: "
                           + "; ".join(problems))


def environment_report(controller: str) -> dict:
    """What a run depends on, here: the digest of clutch_sim's sources, numpy's version (its
    generator draws the samples), and the controller module's import error ('' when it
    imports). Run on every worker, and on this machine to compare."""
    return {"clutch_sim": PACKAGE_DIGEST, "numpy": numpy.__version__,
            "controller": _import_error(controller)}


def _package_digest(package: Path) -> str:
    digest = hashlib.sha256()
    for source in sorted(package.rglob("*.py")):
        digest.update(str(source.relative_to(package)).encode() + b"\0" + source.read_bytes())
    return digest.hexdigest()


# Taken on import, with the rest of clutch_sim: a long-lived worker that loaded an older
# clutch_sim reports that one, not what its disk holds since.
PACKAGE_DIGEST = _package_digest(Path(clutch_sim.__file__).parent)


def _import_error(controller: str) -> str:
    if not controller:
        return ""
    try:
        load_controller(controller)
    except ControllerError as error:  # it names the controller and the remedy
        return str(error)
    except Exception as error:  # whatever else the module raises on import is the answer
        return f"controller {controller}: {type(error).__name__}: {error}"
    return ""


def _differences(expected: dict, report) -> list[str]:
    """What a worker's report lacks against this machine's, each naming the remedy."""
    if isinstance(report, BaseException):  # the probe itself could not run or load there
        return [f"cannot run clutch_sim ({type(report).__name__}: {report}): install the "
                "same clutch_sim on every worker (pip install .[cluster])"]
    problems = []
    if report["clutch_sim"] != expected["clutch_sim"]:
        problems.append("its clutch_sim differs from this machine's: install the same one")
    if report["numpy"] != expected["numpy"]:
        problems.append(f"numpy {report['numpy']}, this machine {expected['numpy']}: the "
                        "samples would differ")
    if report["controller"]:
        problems.append(f"{report['controller']} (on the worker)")
    return problems
