"""A sweep's spec file: what varies and how, checked whole before the first run.

Every refusal is a ConfigFileError or a ParameterError whose message names the spec file and
the culprit (a `vary` entry, a metric, a key), so the CLI reports it in one line."""

import dataclasses
import hashlib
import importlib.util
import math
from dataclasses import dataclass, field
from pathlib import Path

from clutch_sim.config.driveline import CLUTCH_PARAMETERS, SHAFT_FIELDS, SPRING_FIELDS
from clutch_sim.config.parameters import ParameterError, Params
from clutch_sim.config.params_file import ConfigFileError, load_params, read_yaml
from clutch_sim.config.schema import FLOAT, PARAMETERS_BY_NAME, ParamSpec
from clutch_sim.config.values import check_range, coerce
from clutch_sim.run.controller_loop import ControllerInLoop, make_controller
from clutch_sim.run.headless import scenario_params
from clutch_sim.run.scenario import Scenario, load_scenario

CONTROLLER_PREFIX = "controller."
METRICS = ("lock_time", "heat", "peak_temperature", "max_slip", "peak_torque_rate",
           "final_speeds", "stopped")
KEEP = ("none", "failed", "all")
SPEC_KEYS = ("params", "scenario", "controller", "controller_params", "runs", "seed",
             "timeout", "vary", "metrics", "keep", "inputs")
# `inputs` is written by the resolution (DIR/spec.yaml): the sha256 of each file a run
# depends on, so --resume and sweep-rerun refuse a sweep whose files changed since.
INPUTS = ("params", "scenario", "controller")
DEFAULT_TIMEOUT_S = 60.0
# A truncated normal draws again until a value falls within [min, max]: at least this share
# of its draws must, or a sample could take a hundred draws or more.
MIN_KEPT_SHARE = 0.01


@dataclass(frozen=True)
class Uniform:
    low: float
    high: float

    def support(self) -> tuple:
        return (self.low, self.high)

    def draw(self, rng) -> float:
        return float(rng.uniform(self.low, self.high))

    def to_yaml(self) -> dict:
        return {"uniform": [self.low, self.high]}


@dataclass(frozen=True)
class Normal:
    """A normal distribution truncated to [minimum, maximum] by drawing again."""

    mean: float
    std: float
    minimum: float
    maximum: float

    def support(self) -> tuple:
        return (self.minimum, self.maximum)

    def kept_share(self) -> float:
        """The share of the untruncated draws within [minimum, maximum]."""
        def below(value: float) -> float:  # the normal's cumulative distribution
            return 0.5 * (1.0 + math.erf((value - self.mean) / (self.std * math.sqrt(2.0))))

        return below(self.maximum) - below(self.minimum)

    def draw(self, rng) -> float:
        while True:
            value = float(rng.normal(self.mean, self.std))
            if self.minimum <= value <= self.maximum:
                return value

    def to_yaml(self) -> dict:
        return {"normal": {"mean": self.mean, "std": self.std, "min": self.minimum,
                           "max": self.maximum}}


@dataclass(frozen=True)
class Choice:
    """One of the values, each equally likely."""

    values: tuple

    def support(self) -> tuple:
        return self.values

    def draw(self, rng) -> object:
        return self.values[int(rng.integers(len(self.values)))]

    def to_yaml(self) -> dict:
        return {"choice": list(self.values)}


@dataclass(frozen=True)
class Grid:
    """Every value, each in its own grid cell: grids multiply the number of runs."""

    values: tuple

    def support(self) -> tuple:
        return self.values

    def to_yaml(self) -> dict:
        return {"grid": list(self.values)}


@dataclass(frozen=True)
class SweepSpec:
    """A checked spec. Paths are absolute; `vary` maps each varied name to its distribution,
    in the spec's order (the table's column order). `nominal` and `scenario` are the files'
    contents as read once here: an engine ships them with the spec (Dask scatters it once), so
    a worker reads no file."""

    params_path: Path | None
    scenario_path: Path
    nominal: Params = field(compare=False, repr=False)
    scenario: Scenario = field(compare=False, repr=False)
    controller: str = ""  # MODULE:FACTORY, '' for an open-loop run of the scenario
    controller_params: dict = field(default_factory=dict)
    runs: int = 1
    seed: int = 0
    timeout_s: float = DEFAULT_TIMEOUT_S
    vary: dict = field(default_factory=dict)
    metrics: tuple[str, ...] = METRICS
    keep: str = "none"
    inputs: dict = field(default_factory=dict)  # INPUTS -> the file's sha256 (None: none)

    def to_yaml(self) -> dict:
        """The spec as resolved: every key explicit, paths absolute, the inputs' digests."""
        return {"params": None if self.params_path is None else str(self.params_path),
                "scenario": str(self.scenario_path), "controller": self.controller or None,
                "controller_params": dict(self.controller_params), "runs": self.runs,
                "seed": self.seed, "timeout": self.timeout_s,
                "vary": {name: dist.to_yaml() for name, dist in self.vary.items()},
                "metrics": list(self.metrics), "keep": self.keep, "inputs": dict(self.inputs)}


def load_spec(path: str | Path) -> SweepSpec:
    """The spec file at `path`, checked against the parameters and the scenario it names."""
    document = read_yaml(path, "sweep spec")
    source = f"sweep spec '{path}'"
    if not isinstance(document, dict):
        raise ConfigFileError(f"{source}: expected a mapping of {', '.join(SPEC_KEYS)}")
    unknown = [key for key in document if key not in SPEC_KEYS]
    if unknown:
        raise ConfigFileError(f"{source}: unknown key '{unknown[0]}' (the keys are "
                              f"{', '.join(SPEC_KEYS)})")
    base = Path(path).resolve().parent
    if "scenario" not in document:
        raise ConfigFileError(f"{source}: scenario: missing (the scenario file to vary)")
    scenario_path = _file(base, document["scenario"], source, "scenario")
    scenario = load_scenario(scenario_path)
    params_path = (_file(base, document["params"], source, "params")
                   if document.get("params") is not None else scenario.params_path)
    nominal = load_params(params_path)
    controller, controller_params = _controller(document, source)
    spec = SweepSpec(
        params_path=None if params_path is None else Path(params_path).resolve(),
        scenario_path=scenario_path, nominal=nominal, scenario=scenario, controller=controller,
        controller_params=controller_params,
        runs=_whole(document.get("runs", 1), source, "runs", minimum=1),
        seed=_whole(document.get("seed", 0), source, "seed", minimum=0),
        timeout_s=_timeout(document.get("timeout", DEFAULT_TIMEOUT_S), source),
        vary=_vary(document.get("vary") or {}, source),
        metrics=_metrics(document.get("metrics", list(METRICS)), source),
        keep=_keep(document.get("keep", "none"), source),
        inputs=_input_digests(params_path, scenario_path, controller))
    _check_inputs_unchanged(document.get("inputs"), spec.inputs, source)
    check_names(spec, nominal, scenario, source)
    scenario_params(nominal, scenario)  # the scenario against the plant, before any run
    if controller:
        # Refused here, not in every run: a controller that cannot load, does not fit the
        # plant or commands an input the scenario gives.
        ControllerInLoop(make_controller(controller, nominal, controller_params), controller,
                         nominal, scenario)
    return spec


def _input_digests(params_path, scenario_path: Path, controller: str) -> dict:
    """The sha256 of the parameters file, the scenario and the controller's module source
    (None where there is none: the defaults, no controller, a module without a file)."""
    module = importlib.util.find_spec(controller.partition(":")[0]) if controller else None
    files = {"params": params_path, "scenario": scenario_path,
             "controller": module.origin if module is not None else None}
    return {key: None if path is None or not Path(path).is_file()
            else hashlib.sha256(Path(path).read_bytes()).hexdigest()
            for key, path in files.items()}


def _check_inputs_unchanged(recorded: object, now: dict, source: str) -> None:
    """A resolved spec's recorded digests against the files as they are now."""
    if recorded is None:
        return
    if not isinstance(recorded, dict) or set(recorded) != set(INPUTS):
        raise ConfigFileError(f"{source}: inputs: must map {', '.join(INPUTS)} to digests "
                              "(clutch-sim sweep writes it)")
    for key in INPUTS:
        if recorded[key] != now[key]:
            raise ConfigFileError(f"{source}: inputs: the {key} file changed since the sweep "
                                  "began: its runs would not be the table's")


def _file(base: Path, value: object, source: str, key: str) -> Path:
    if not isinstance(value, str) or not value:
        raise ConfigFileError(f"{source}: {key}: must be a file name")
    path = (base / value).resolve()
    if not path.is_file():
        raise ConfigFileError(f"{source}: {key}: no file {path}")
    return path


def _controller(document: dict, source: str) -> tuple[str, dict]:
    controller = document.get("controller") or ""
    if not isinstance(controller, str) or (controller and controller.count(":") != 1):
        raise ConfigFileError(f"{source}: controller: {controller!r} is not MODULE:FACTORY")
    params = document.get("controller_params") or {}
    if not isinstance(params, dict) or not all(isinstance(key, str) for key in params):
        raise ConfigFileError(f"{source}: controller_params: must be a mapping of names")
    if params and not controller:
        raise ConfigFileError(f"{source}: controller_params: given without a controller")
    return controller, dict(params)


def _whole(value: object, source: str, key: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
        raise ConfigFileError(f"{source}: {key}: {value!r} must be a whole number of at "
                              f"least {minimum}")
    return value


def _timeout(value: object, source: str) -> float:
    if not _is_number(value) or value <= 0:
        raise ConfigFileError(f"{source}: timeout: {value!r} must be a positive number of "
                              "seconds of wall time")
    return float(value)


def _metrics(value: object, source: str) -> tuple[str, ...]:
    if not isinstance(value, list) or not value:
        raise ConfigFileError(f"{source}: metrics: must be a list of {', '.join(METRICS)}")
    for metric in value:
        if metric not in METRICS:
            raise ConfigFileError(f"{source}: metrics: unknown metric {metric!r} (the metrics "
                                  f"are {', '.join(METRICS)})")
    if len(set(value)) != len(value):
        raise ConfigFileError(f"{source}: metrics: a metric is listed twice")
    return tuple(value)


def _keep(value: object, source: str) -> str:
    if value not in KEEP:
        raise ConfigFileError(f"{source}: keep: {value!r} must be one of {', '.join(KEEP)}")
    return value


def _is_number(value: object) -> bool:
    return (not isinstance(value, bool) and isinstance(value, (int, float))
            and math.isfinite(value))


def _vary(document: object, source: str) -> dict:
    if not isinstance(document, dict):
        raise ConfigFileError(f"{source}: vary: must be a mapping of parameter names")
    return {name: distribution(entry, f"{source}: vary: {name}")
            for name, entry in document.items()}


def distribution(entry: object, where: str):
    """One `vary` entry: {uniform: [a, b]}, {normal: {mean, std, min, max}}, {choice: [..]}
    or {grid: [..]}."""
    if not isinstance(entry, dict) or len(entry) != 1:
        raise ConfigFileError(f"{where}: must be one of {{uniform: [a, b]}}, {{normal: {{mean, "
                              "std, min, max}}, {choice: [...]}, {grid: [...]}")
    (kind, value), = entry.items()
    if kind == "uniform":
        if not (isinstance(value, list) and len(value) == 2 and all(map(_is_number, value))
                and value[0] < value[1]):
            raise ConfigFileError(f"{where}: uniform: {value!r} must be [a, b] with a < b")
        return Uniform(float(value[0]), float(value[1]))
    if kind == "normal":
        keys = ("mean", "std", "min", "max")
        if not (isinstance(value, dict) and sorted(value) == sorted(keys)
                and all(_is_number(value[key]) for key in keys)):
            raise ConfigFileError(f"{where}: normal: must give the numbers mean, std, min, max")
        if not (value["std"] > 0 and value["min"] <= value["mean"] <= value["max"]
                and value["min"] < value["max"]):
            raise ConfigFileError(f"{where}: normal: needs std > 0 and min <= mean <= max, "
                                  "min < max")
        normal = Normal(*(float(value[key]) for key in keys))
        if normal.kept_share() < MIN_KEPT_SHARE:  # drawing again would take too long
            raise ConfigFileError(f"{where}: normal: std {normal.std:g} is so wide that "
                                  f"[min, max] keeps {normal.kept_share():.2%} of its draws "
                                  f"(at least {MIN_KEPT_SHARE:.0%}): use uniform")
        return normal
    if kind in ("choice", "grid"):
        if not (isinstance(value, list) and value
                and all(isinstance(v, (bool, int, float, str)) for v in value)):
            raise ConfigFileError(f"{where}: {kind}: must be a non-empty list of values")
        return (Choice if kind == "choice" else Grid)(tuple(value))
    raise ConfigFileError(f"{where}: unknown distribution {kind!r} (uniform, normal, choice, "
                          "grid)")


def check_names(spec: SweepSpec, nominal: Params, scenario: Scenario, source: str) -> None:
    """Every varied name is a parameter (or a controller parameter) the run can take, and
    every value of its distribution's support is within the parameter's range."""
    overridden = set(scenario.initial_overrides)
    for name, dist in spec.vary.items():
        if name.startswith(CONTROLLER_PREFIX):
            key = name[len(CONTROLLER_PREFIX):]
            if not spec.controller:
                raise ConfigFileError(f"{source}: vary: {name}: a controller.* parameter "
                                      "varies only with a controller")
            if key not in spec.controller_params:
                raise ConfigFileError(f"{source}: vary: {name}: '{key}' is not in "
                                      "controller_params (give its nominal value there)")
            continue
        if name in overridden:
            raise ConfigFileError(f"{source}: vary: {name}: the scenario's initial: sets it "
                                  "for every run")
        try:
            _check_values(nominal, name, dist)
        except ParameterError as error:  # it may name another parameter: say which entry
            raise ConfigFileError(f"{source}: vary: {name}: {error}") from None


def _check_values(nominal: Params, name: str, dist) -> None:
    _check_known(nominal, name, dist.support()[0])
    schema = parameter_spec(name)
    if schema is None:
        return
    if schema.kind != FLOAT and isinstance(dist, (Uniform, Normal)):
        raise ParameterError(name, dist.to_yaml(), f"draws real numbers: the parameter "
                                                   f"is {schema.kind}")
    named = dataclasses.replace(schema, name=name)
    for value in dist.support():
        check_range(named, coerce(named, value))


def _check_known(nominal: Params, name: str, value: object) -> None:
    """A name the parameter set holds is known; any other (a driveline element's field left
    at its default) is known if the set takes it."""
    if name not in nominal:
        nominal.replace({name: value})


def parameter_spec(name: str) -> ParamSpec | None:
    """The schema entry whose type and range a name has (a driveline clutch's parameter, a
    shaft's or a spring's field), None where its bounds are not the schema's alone."""
    if name in PARAMETERS_BY_NAME:
        return PARAMETERS_BY_NAME[name]
    section, _, rest = name.partition(".")
    field_name = rest.partition(".")[2]
    if section == "clutches" and field_name in CLUTCH_PARAMETERS:
        return PARAMETERS_BY_NAME[field_name]
    if section == "shafts":
        return SHAFT_FIELDS.get(field_name)
    if section == "springs":
        return SPRING_FIELDS.get(field_name)
    return None
