"""The examples of the README and docs/ run as written, wherever a page now holds them: the
controller against a real lockstep node (a newcomer's first program must work, and give the
momentum-conserving lock speed), the test of a controller team through the clutch_plant
fixture, as pytest runs a team's file, and the headless actuator run with `clutch-sim` on
PATH. Every python block of the pages is one of these, so none goes unrun; every relative
link of the pages leads to a file (and heading) that exists."""

import csv
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from support import CONFIG, ROOT, NodeProcess, child_env, cli_command, unique_domain_id

BASE_INERTIA_KG_M2, FOLLOWER_INERTIA_KG_M2 = 0.1, 0.2  # config/cone_clutch.yaml defaults
BASE_SPEED_RAD_S = 200.0

DOC_PAGES = (ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md")))
CONTROLLER_HEADING = "A controller in 15 lines"
FIXTURE_HEADING = "Testing a controller: the clutch_plant fixture"
ACTUATOR_HEADING = "Actuators: pressures and travels, fill, kiss point, wear"
HYDRAULIC_LOCK_TIME_S = 0.565  # docs/model.md: the hydraulic scenario "locks at 0.565 s"

LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")
INLINE_CODE = re.compile(r"`[^`]*`")


@dataclass
class Block:
    heading: str  # the heading the block is under
    language: str
    code: str


@dataclass
class Page:
    path: Path
    headings: list[str] = field(default_factory=list)
    blocks: list[Block] = field(default_factory=list)
    prose: str = ""  # the text outside fenced blocks


def read_page(path: Path) -> Page:
    """A markdown page split into its headings, fenced blocks and prose. A `#` line inside a
    fenced block is code (a shell comment), not a heading."""
    page, heading, language, code = Page(path), "", None, []
    for line in path.read_text().splitlines(keepends=True):
        fence = line.strip().startswith("```")
        if language is None and fence:
            language, code = line.strip()[3:], []
        elif language is None:
            page.prose += line
            if line.startswith("#"):
                heading = line.lstrip("#").strip()
                page.headings.append(heading)
        elif line.strip() == "```":
            page.blocks.append(Block(heading, language, "".join(code)))
            language = None
        else:
            code.append(line)
    return page


def doc_blocks(language: str) -> list[Block]:
    return [block for path in DOC_PAGES for block in read_page(path).blocks
            if block.language == language]


def doc_block(heading: str, language: str) -> str:
    """The one `language` block under `heading`, on whichever page holds it."""
    found = [block.code for block in doc_blocks(language) if block.heading == heading]
    assert len(found) == 1, f"{len(found)} {language} blocks under '{heading}' in the docs"
    return found[0]


def test_every_python_block_of_the_docs_is_run_here():
    headings = sorted(block.heading for block in doc_blocks("python"))
    assert headings == sorted([CONTROLLER_HEADING, FIXTURE_HEADING])


def test_the_readme_controller_locks_the_clutch_at_the_common_speed(tmp_path):
    script = tmp_path / "controller.py"
    script.write_text(doc_block(CONTROLLER_HEADING, "python"))
    domain_id = unique_domain_id()
    node = NodeProcess(domain_id, ["-r", "__ns:=/clutch", "-p", "sim.mode:=lockstep",
                                   "-p", f"initial.base_speed:={BASE_SPEED_RAD_S}"])
    try:
        done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                              timeout=60, env=child_env(domain_id), check=False)
    finally:
        node.stop()
    assert done.returncode == 0, done.stderr
    speeds = [float(v) for v in re.findall(r"[-\d.e]+", done.stdout.split(":", 1)[1])]
    common = BASE_INERTIA_KG_M2 * BASE_SPEED_RAD_S / (BASE_INERTIA_KG_M2
                                                      + FOLLOWER_INERTIA_KG_M2)
    assert speeds == pytest.approx([common, common], rel=1e-9)


def test_the_docs_fixture_test_passes_as_a_teams_test_file(tmp_path):
    test_file = doc_block(FIXTURE_HEADING, "python")
    assert len(test_file.strip().splitlines()) < 15
    (tmp_path / "test_team.py").write_text(test_file)
    env = {key: value for key, value in os.environ.items() if not key.startswith("PYTEST_")}
    done = subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider",
                           "test_team.py"], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=120, check=False)
    assert done.returncode == 0 and "1 passed" in done.stdout, done.stdout + done.stderr
    assert not (tmp_path / "clutch_sim_bags").exists()  # a passing test keeps no bag


def test_the_docs_actuator_command_runs_and_locks_when_the_page_says(tmp_path):
    # The block as written, in a folder of its own: its config/ paths are the repository's,
    # and `clutch-sim` is this interpreter's CLI (as .venv/bin/clutch-sim is, activated).
    (tmp_path / "config").symlink_to(CONFIG)
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "clutch-sim").write_text(f'#!/bin/sh\nexec {shlex.join(cli_command())} "$@"\n')
    (bin_dir / "clutch-sim").chmod(0o755)
    env = child_env(PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    done = subprocess.run(["bash", "-e", "-c", doc_block(ACTUATOR_HEADING, "bash")],
                          cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120,
                          check=False)
    assert done.returncode == 0, done.stderr
    with open(tmp_path / "wet.csv", newline="") as rows:
        lock_time_s = next(float(row["time"]) for row in csv.DictReader(rows)
                           if row["locked"] == "1")
    assert lock_time_s == pytest.approx(HYDRAULIC_LOCK_TIME_S)


def heading_anchor(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    return re.sub(r"[^\w\- ]", "", heading.lower()).replace(" ", "-")


def anchors(page: Page) -> set[str]:
    """Every heading's anchor; GitHub numbers a repeated one: `name`, `name-1`, ..."""
    found, seen = set(), {}
    for heading in page.headings:
        anchor = heading_anchor(heading)
        found.add(f"{anchor}-{seen[anchor]}" if anchor in seen else anchor)
        seen[anchor] = seen.get(anchor, 0) + 1
    return found


def relative_links(page: Page) -> list[str]:
    return [target for target in LINK.findall(INLINE_CODE.sub("", page.prose))
            if not re.match(r"[a-z]+:", target)]


def broken_link(page: Page, target: str) -> str | None:
    """Why `target`, a link of `page`, leads nowhere; None if it resolves."""
    path, _, anchor = target.partition("#")
    resolved = (page.path.parent / path).resolve() if path else page.path
    if not resolved.is_relative_to(ROOT) or not resolved.exists():
        return f"{page.path.name}: {target}: no such file in the repository"
    if anchor and (resolved.suffix != ".md" or anchor not in anchors(read_page(resolved))):
        return f"{page.path.name}: {target}: no heading #{anchor} in {resolved.name}"
    return None


def test_every_relative_link_of_the_docs_resolves():
    pages = [read_page(path) for path in DOC_PAGES]
    assert sum(len(relative_links(page)) for page in pages) > 0
    broken = [broken_link(page, target) for page in pages for target in relative_links(page)]
    assert [reason for reason in broken if reason] == []


def test_the_readme_links_every_docs_page():
    readme = read_page(ROOT / "README.md")
    linked = {(ROOT / target.partition("#")[0]).resolve() for target in relative_links(readme)}
    assert [path.name for path in DOC_PAGES[1:] if path not in linked] == []
