"""The default engine: a process pool on this machine (pebble). A worker that dies fails only
its run, and a run beyond its wall time is killed with its worker if it does not stop
itself between ticks first (a controller stuck in a tick); either is that run's failed row
and the pool starts a new worker for the rest."""

import signal
from collections.abc import Callable, Iterable
from concurrent.futures import FIRST_COMPLETED, wait
from concurrent.futures import TimeoutError as FutureTimeout

from pebble import ProcessExpired, ProcessPool

from clutch_sim.run.headless import settle_heap
from clutch_sim.sweep.runner import (
    WORKER_DIED,
    RunResult,
    run_one,
    timeout_failure,
    worker_error,
)
from clutch_sim.sweep.sampling import run_values
from clutch_sim.sweep.spec import SweepSpec

# Beyond the run's own timeout (which it checks every tick), the pool kills the worker: a
# run that does not come back between ticks.
KILL_GRACE_S = 2.0
# Runs scheduled ahead per worker: enough to keep every worker busy, few enough that
# pebble's manager, which walks every scheduled task ten times a second, stays cheap.
AHEAD_PER_WORKER = 2

_worker_spec: SweepSpec | None = None  # the sweep's spec, given to each worker once

Task = Callable[[SweepSpec, int], RunResult]


def run_in_pool(spec: SweepSpec, indices: Iterable[int], workers: int,
                on_result: Callable[[RunResult], None], task: Task = run_one) -> None:
    """Run `task(spec, index)` for every index on `workers` processes, calling `on_result`
    in this process with each result as it comes (in any order). An exception from
    `on_result` (Ctrl-C) stops the pool at once, the runs under way discarded."""
    pool = ProcessPool(max_workers=workers, initializer=_start_worker, initargs=(spec,))
    pending, futures = iter(indices), {}

    def schedule_next() -> None:
        index = next(pending, None)
        if index is not None:
            future = pool.schedule(_run_task, args=(task, index),
                                   timeout=spec.timeout_s + KILL_GRACE_S)
            futures[future] = index

    try:
        for _ in range(AHEAD_PER_WORKER * workers):
            schedule_next()
        while futures:
            done, _ = wait(futures, return_when=FIRST_COMPLETED)
            for future in done:
                index = futures.pop(future)
                schedule_next()
                on_result(_result(spec, index, future))
        pool.close()
    finally:
        pool.stop()
        pool.join()


def _start_worker(spec: SweepSpec) -> None:
    """Ctrl-C is the parent's to handle, between runs: a worker never sees it. The spec
    comes once here (forked, not pickled), not with every task."""
    global _worker_spec
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    settle_heap()
    _worker_spec = spec


def _run_task(task: Task, index: int) -> RunResult:
    return task(_worker_spec, index)


def _result(spec: SweepSpec, index: int, future) -> RunResult:
    try:
        return future.result()
    except FutureTimeout:
        return RunResult(index, run_values(spec, index), failure=timeout_failure(spec.timeout_s))
    except ProcessExpired:
        return RunResult(index, run_values(spec, index), failure=WORKER_DIED)
    except Exception as error:  # the task could not be sent or its result not returned
        return RunResult(index, run_values(spec, index), failure=worker_error(error))
