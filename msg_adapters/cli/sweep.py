"""`clutch-sim sweep`: the runs of a sweep spec on this machine's cores (or a Dask cluster),
into DIR/results.csv, with DIR/spec.yaml as resolved and the kept bags in DIR/bags/."""

import argparse
import functools
import os
from pathlib import Path
from types import SimpleNamespace

import yaml

from clutch_sim.bag.metadata import METADATA_FILE_NAME
from clutch_sim.config.params_file import ConfigFileError
from clutch_sim.sweep.pool import run_in_pool
from clutch_sim.sweep.runner import RunResult, run_one
from clutch_sim.sweep.sampling import run_count
from clutch_sim.sweep.spec import SweepSpec, load_spec
from clutch_sim.sweep.table import BAGS_DIR, RESULTS_FILE, SPEC_FILE, ResultsTable, columns
from msg_adapters.cli.interrupt import StopBetweenTicks
from msg_adapters.cli.progress import ProgressBar

HELP = "run a sweep spec's variants of a run and tabulate their metrics"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("spec", metavar="SPEC.yaml", help="the sweep spec")
    parser.add_argument("--out", required=True, metavar="DIR",
                        help="the sweep's directory (refused if it exists, unless --resume)")
    parser.add_argument("--workers", type=_positive_int, default=len(os.sched_getaffinity(0)),
                        metavar="N", help="worker processes (default: this machine's cores)")
    parser.add_argument("--resume", action="store_true",
                        help="complete the sweep in DIR: run only the rows it lacks")
    parser.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                        help="run on this Dask distributed cluster instead (pip install "
                             ".[cluster])")


def _positive_int(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text} is not at least 1")
    return value


def run(args: argparse.Namespace) -> int:
    spec = load_spec(args.spec)  # the whole spec is checked before anything is written
    run_on_cluster = cluster_engine(spec, args)  # and the engine, before DIR exists
    out = Path(args.out)
    prepare_directory(out, spec, args.resume)
    nominal, scenario = spec.nominal, spec.scenario
    table = ResultsTable.resume(out / RESULTS_FILE, columns(spec, nominal.driveline))
    count = run_count(spec)
    todo = [index for index in range(count) if index not in table.rows]
    if spec.keep != "none":
        (out / BAGS_DIR).mkdir(exist_ok=True)
    task = (functools.partial(recorded_run, bags_dir=out / BAGS_DIR) if spec.keep == "all"
            else run_one)
    try:
        with ProgressBar(count * scenario.duration_s, unit="s", quiet=args.quiet,
                         description=f"sweep {Path(args.spec).name}") as bar, \
                StopBetweenTicks() as interrupt:
            def on_result(result: RunResult) -> None:
                table.add(result)
                bar.advance_to(len(table.rows) * scenario.duration_s)
                interrupt.observe(None)  # Ctrl-C: stop here, between runs

            if run_on_cluster is not None:
                run_on_cluster(spec, todo, args.scheduler, on_result)
            else:
                run_in_pool(spec, todo, args.workers, on_result, task)
    except KeyboardInterrupt:
        raise KeyboardInterrupt(f"{out / RESULTS_FILE} holds {len(table.rows)} of {count} "
                                "runs; --resume completes it") from None
    finally:
        table.finish()  # sorted, whatever stopped the sweep
    failed = [index for index, cells in sorted(table.rows.items()) if cells[-1]]
    if spec.keep == "failed":
        keep_failed_bags(spec, failed, out / BAGS_DIR, args)
    print(f"runs                {count} ({len(todo)} run now), {len(failed)} failed")
    print(f"table               {out / RESULTS_FILE}")
    if spec.keep != "none":
        print(f"bags                {out / BAGS_DIR}")
    return 0


def prepare_directory(out: Path, spec: SweepSpec, resume: bool) -> None:
    """DIR with the resolved spec; an existing DIR only with --resume, for the same spec."""
    resolved = yaml.safe_dump(spec.to_yaml(), sort_keys=False)
    spec_path = out / SPEC_FILE
    if out.exists() and not resume:
        raise ConfigFileError(f"--out {out}: exists (--resume completes the sweep in it)")
    if resume and spec_path.exists() and spec_path.read_text(encoding="utf-8") != resolved:
        load_spec(spec_path)  # the same spec, but a file it names has changed: say which
        raise ConfigFileError(f"--resume: {spec_path} is another sweep's spec")
    if resume and not spec_path.exists() and out.exists() and any(out.iterdir()):
        raise ConfigFileError(f"--resume: {out} holds no {SPEC_FILE}: not a sweep's directory")
    out.mkdir(parents=True, exist_ok=True)
    spec_path.write_text(resolved, encoding="utf-8")


def cluster_engine(spec: SweepSpec, args: argparse.Namespace):
    """The Dask engine's run_on_cluster with --scheduler (None: the pool), refused before
    anything is written when it cannot run this sweep."""
    if not args.scheduler:
        return None
    if spec.keep == "all":
        raise ConfigFileError("--scheduler: keep: all records on this machine only "
                              "(keep: none or failed)")
    try:
        from clutch_sim.sweep.dask_engine import run_on_cluster
    except ImportError as error:
        raise ConfigFileError(f"--scheduler: the Dask engine cannot load ({error}); "
                              "pip install .[cluster]") from None
    return run_on_cluster


def keep_failed_bags(spec: SweepSpec, failed: list[int], bags_dir: Path,
                     args: argparse.Namespace) -> None:
    """Record the failed runs again, in the pool (a run that killed its worker does so
    again): runs are deterministic, so each bag is the run of its row. Cheaper than
    recording every run to keep a few."""
    # A bag without its metadata.yaml was cut short (its recording killed): record it again.
    missing = [index for index in failed
               if not (bags_dir / str(index) / METADATA_FILE_NAME).exists()]
    if missing:
        task = functools.partial(recorded_run, bags_dir=bags_dir)
        run_in_pool(spec, missing, args.workers, lambda _result: None, task)


def recorded_run(spec: SweepSpec, index: int, bags_dir: Path) -> RunResult:
    """Run `index` recorded to bags_dir/<index> (a pool task: a module-level function)."""
    return run_one(spec, index, bags_dir / str(index), start_recorder=start_bag_recorder)


def start_bag_recorder(bag_path: Path, run_params, scenario, closed: bool):
    """The recorder `clutch-sim simulate --record` uses, so a sweep's bag is a simulate
    bag of the run (an earlier, half-written bag of the run is replaced)."""
    from msg_adapters.cli.simulate import start_recorder

    return start_recorder(SimpleNamespace(record=bag_path, overwrite=True), run_params,
                          scenario, closed=closed)

