"""pytest plugin (entry point `pytest11`): the fixture `clutch_plant` and its bags.

`clutch_plant(params_file=None, overrides=None, mode="lockstep", **options)` starts a
msg_adapters.testing.SimulatedPlant recording to a bag, and stops every plant it started
when the test ends. A failing test keeps its bags and names them in its report with the
`clutch-sim review` command; a passing test's bags are deleted unless
`--clutch-sim-keep-bags`. Nothing of ROS is imported until a test asks for the fixture, so
test runs that do not use it are neither slowed down nor broken by it.
"""

import re
import shutil
from pathlib import Path

import pytest

DEFAULT_BAG_DIR = "clutch_sim_bags"  # in the rootdir
_RECORDED = pytest.StashKey[list]()  # a test's bag directories
_FAILED = pytest.StashKey[bool]()  # whether its setup or call failed


def pytest_addoption(parser) -> None:
    group = parser.getgroup("clutch_sim", "clutch_sim plant under test (fixture clutch_plant)")
    group.addoption("--clutch-sim-keep-bags", action="store_true",
                    help="keep the bag of every clutch_plant, not only of failing tests")
    group.addoption("--clutch-sim-bag-dir", metavar="DIR",
                    help=f"where clutch_plant records its bags (default: {DEFAULT_BAG_DIR}/ "
                         "in the rootdir)")


def pytest_configure(config) -> None:
    # rclpy, imported by the fixture, imports lark, which imports modules Python 3.11
    # deprecates: noise in a team's report that is neither theirs nor ours to fix.
    config.addinivalue_line("filterwarnings", "ignore::DeprecationWarning:lark.*")


def bag_root(config) -> Path:
    option = config.getoption("--clutch-sim-bag-dir")
    return Path(option).resolve() if option else config.rootpath / DEFAULT_BAG_DIR


@pytest.fixture
def clutch_plant(request):
    """Factory: `clutch_plant(params_file=None, overrides=None, mode="lockstep", **options)`
    -> a started SimulatedPlant recording to a bag; every plant is stopped at teardown."""
    from msg_adapters.testing import SimulatedPlant  # ROS only for the tests that use it

    root = bag_root(request.config)
    name = re.sub(r"[^A-Za-z0-9_.-]+", "_", request.node.name).strip("_")
    bags = request.node.stash.setdefault(_RECORDED, [])
    plants = []

    def start(params_file=None, overrides=None, mode="lockstep", **options):
        bag = root / (name if not plants else f"{name}_{len(plants) + 1}")
        for stale in (bag, _log_dir(bag)):  # of an earlier run of this test
            shutil.rmtree(stale, ignore_errors=True)
        bag.parent.mkdir(parents=True, exist_ok=True)
        bags.append(bag)
        plant = SimulatedPlant(params_file, overrides, mode, bag=bag, log_dir=_log_dir(bag),
                               **options)
        plants.append(plant)
        return plant

    yield start
    for plant in plants:
        plant.stop()
    if not (request.node.stash.get(_FAILED, False)
            or request.config.getoption("--clutch-sim-keep-bags")):
        for bag in bags:
            shutil.rmtree(bag, ignore_errors=True)
            shutil.rmtree(_log_dir(bag), ignore_errors=True)
        _remove_if_empty(root)


def _log_dir(bag: Path) -> Path:
    """The node's and the controller's output, beside the bag."""
    return bag.with_name(bag.name + ".logs")


def _remove_if_empty(path: Path) -> None:
    try:
        path.rmdir()
    except OSError:  # not empty (another test's, another worker's) or gone
        pass


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    bags = item.stash.get(_RECORDED, [])
    if report.when in ("setup", "call") and report.failed and bags:
        item.stash[_FAILED] = True
        lines = [f"{bag}  (review: clutch-sim review {bag}; node output in {_log_dir(bag)})"
                 for bag in bags]
        report.sections.append(("clutch_sim bags (kept)", "\n".join(lines)))
        report.user_properties.extend(("clutch_sim_bag", str(bag)) for bag in bags)
