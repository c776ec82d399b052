"""Our driveline against the Modelica Standard Library's reference results: the errors.

`extract GIT_DIR` writes test/data/msl/ from a clone of github.com/modelica/
MAP-LIB_ReferenceResults (branch v4.1.0; `git --git-dir=GIT_DIR show` reads it, no work
tree needed): for each case of test/unit/test_msl_reference.py, the columns it compares;
one row per SPACING_S (every row of a coarser output), every event row (Dymola writes an
event as two rows at one time) and the rows on either side of one; each value to DIGITS
significant digits.

`errors` (the default) runs every case and prints, per signal, the largest error as a % of
the reference's range (with its time, our value and the reference's), and the timing error
of every lock and release:

    python bench/studies/msl_reference.py extract /path/to/MAP-LIB_ReferenceResults/.git
    python bench/studies/msl_reference.py errors
"""

import argparse
import csv
import io
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path[:0] = [str(ROOT), str(ROOT / "test" / "unit")]

import test_msl_reference as msl  # noqa: E402  (after the path it is found on)

BRANCH = "v4.1.0"
SPACING_S = 2.5e-3  # rows kept between events: one per output interval, at least this apart
DIGITS = 10  # significant digits kept: the results' own tolerance is 1e-6
EXAMPLES = "Modelica/Mechanics/Rotational/Examples"


def git_show(git_dir: str, path: str) -> str:
    return subprocess.run(["git", f"--git-dir={git_dir}", "show", f"{BRANCH}:{path}"],
                          check=True, capture_output=True, text=True).stdout


def needed_columns(case) -> list[str]:
    """The reference columns the case's expressions read, found by reading them."""
    seen: list[str] = []

    class Recorder(dict):
        def __missing__(self, column):
            seen.append(column)
            return msl.np.zeros(1)

    recorder = Recorder()
    for expression in (*case.signals.values(), *case.stuck.values()):
        expression(recorder)
    return list(dict.fromkeys(seen))


def kept_rows(times: list[str], interval_s: float) -> list[int]:
    every = max(1, round(SPACING_S / interval_s))
    events = {i for i in range(1, len(times)) if times[i] == times[i - 1]}
    near_events = {j for i in events for j in (i - 2, i - 1, i, i + 1)}
    return [i for i in range(len(times))
            if i % every == 0 or i in near_events or i == len(times) - 1]


def settings(creation_text: str) -> dict[str, str]:
    """StopTime and Interval of the run, from its creation.txt."""
    found = {}
    for line in creation_text.splitlines():
        key, _, value = line.partition("=")
        if key in ("StopTime", "Interval"):
            found[key] = value.split("//")[0].strip()
    return found


def extract(git_dir: str) -> None:
    msl.DATA.mkdir(parents=True, exist_ok=True)
    for case in msl.CASES:
        folder = f"{EXAMPLES}/{case.name}"
        rows = list(csv.reader(io.StringIO(git_show(git_dir, f"{folder}/{case.name}.csv"))))
        header, body = rows[0], rows[1:]
        columns = ["time", *needed_columns(case)]
        picks = [header.index(column) for column in columns]
        run = settings(git_show(git_dir, f"{folder}/creation.txt"))
        out = io.StringIO()
        out.write(f"# StopTime={run['StopTime']} Interval={run['Interval']}\n")
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(columns)
        kept = kept_rows([row[0] for row in body], float(run["Interval"]))
        for i in kept:
            writer.writerow([f"{float(body[i][p]):.{DIGITS}g}" for p in picks])
        path = msl.DATA / f"{case.name}.csv"
        path.write_text(out.getvalue())
        print(f"{path.relative_to(ROOT)}: {len(kept)} of {len(body)} rows, "
              f"columns {columns[1:]}")


def errors() -> None:
    for case in msl.CASES:
        print(msl.report(case, msl.compare(case)), flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command")
    sub.add_parser("errors")
    source = sub.add_parser("extract")
    source.add_argument("git_dir")
    args = parser.parse_args()
    if args.command == "extract":
        extract(args.git_dir)
    else:
        errors()


if __name__ == "__main__":
    main()
