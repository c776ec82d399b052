"""`clutch-sim` as a user meets it: errors in one line in the CLI's words, a closed pipe,
and the progress bars, which show on a terminal only. Every command runs as a real process
(a pseudo-terminal stands in for the user's) with a hard timeout."""

import os
import subprocess

import pytest

from msg_adapters.cli.main import SUBCOMMANDS, main
from support import (
    ROOT,
    TerminalRun,
    child_env,
    cli_command,
    record_scenario,
    run_cli,
    unique_domain_id,
)

TERMINAL_TIMEOUT_S = 60.0


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """A scenario file and the bag `clutch-sim simulate` recorded from it."""
    return record_scenario(tmp_path_factory.mktemp("cli"))


def assert_one_line_error(result: subprocess.CompletedProcess, start: str) -> None:
    assert result.returncode == 2, result.stderr
    assert len(result.stderr.splitlines()) == 1, result.stderr
    assert result.stderr.startswith(start), result.stderr
    assert "Traceback" not in result.stderr and "usage:" not in result.stderr


@pytest.mark.parametrize(("args", "start"), [
    (("replay", "DIR", "--bogus"),
     "clutch-sim replay: error: unrecognized arguments: --bogus (see 'clutch-sim replay --help')"),
    (("recover",), "clutch-sim recover: error: the following arguments are required: DIR"),
    (("simulate", "--scenario", "s.yaml", "--csv"),
     "clutch-sim simulate: error: argument --csv: expected one argument"),
    (("nope",), "clutch-sim: error: argument COMMAND: invalid choice: 'nope'"),
])
def test_a_bad_command_line_is_one_line_naming_the_subcommand(args, start):
    assert_one_line_error(run_cli(*args, timeout_s=60), start)


@pytest.mark.parametrize("name", SUBCOMMANDS)
def test_every_subcommand_takes_quiet(name, capsys):
    with pytest.raises(SystemExit) as exit_code:
        main([name, "--help"])
    assert exit_code.value.code == 0
    assert "--quiet" in capsys.readouterr().out


def test_an_existing_bag_names_the_flag_and_the_nodes_parameter(recorded):
    scenario, bag = recorded
    result = run_cli("simulate", "--scenario", str(scenario), "--record", str(bag),
                     timeout_s=60)
    assert_one_line_error(result, f"clutch-sim simulate: error: bag directory {bag} already "
                                  "exists")
    assert "--overwrite" in result.stderr and "record.overwrite:=true" in result.stderr
    assert "overwrite=True" not in result.stderr


def test_output_into_a_closed_pipe_ends_silently(recorded):
    _, bag = recorded
    read_end, write_end = os.pipe()
    os.close(read_end)  # as `| head -1` does once it has its line
    try:
        result = subprocess.run(cli_command("review", str(bag)), cwd=ROOT, stdout=write_end,
                                stderr=subprocess.PIPE, text=True, env=child_env(),
                                timeout=60, check=False)
    finally:
        os.close(write_end)
    assert (result.returncode, result.stderr) == (2, "")


def run_on_terminal(*args: str, domain_id: int) -> tuple[int, str]:
    """`clutch-sim ARGS` with stderr on a pseudo-terminal: the exit code and everything
    written to the terminal."""
    run = TerminalRun(*args, domain_id=domain_id)
    code, _ = run.finish(TERMINAL_TIMEOUT_S)
    return code, run.shown


@pytest.mark.parametrize("where", ["terminal", "terminal --quiet", "pipe"])
def test_replay_shows_a_bar_over_the_bags_seconds_on_a_terminal_only(recorded, where):
    _, bag = recorded
    args = ("replay", str(bag), "--wait-for-subscribers", "0",
            *(["--quiet"] if "--quiet" in where else []))
    if where == "pipe":
        result = run_cli(*args, env={"ROS_DOMAIN_ID": str(unique_domain_id())})
        code, stderr = result.returncode, result.stderr
    else:
        code, stderr = run_on_terminal(*args, domain_id=unique_domain_id())
    assert code == 0, stderr
    *before, finished = stderr.strip().splitlines()
    assert finished.startswith("[replay] finished: "), stderr
    bar = "replay:" in stderr and "/0.5 s [" in stderr and "s/s]" in stderr  # rate, time left
    assert bar == (where == "terminal"), stderr
    assert before == [] or where == "terminal", stderr  # nothing else: the bar's own line


def test_recover_shows_a_bar_over_the_files_bytes_on_a_terminal(recorded, tmp_path):
    _, bag = recorded
    damaged = tmp_path / "damaged"
    damaged.mkdir()
    data = next(bag.glob("*.mcap")).read_bytes()
    (damaged / "damaged_0.mcap").write_bytes(data[:len(data) * 2 // 3])  # a killed recording
    code, terminal = run_on_terminal("recover", str(damaged), domain_id=unique_domain_id())
    assert code == 0, terminal
    assert "recover:" in terminal and "%|" in terminal and "B/s]" in terminal, terminal
