"""Sweep specifications: what to vary, and the list of runs it expands to.

A sweep spec is a TOML file::

    experiment = "guide-dog"      # the base experiment (the only one so far)
    scenario = "guide_dog"        # shipped scenario name or TOML path
    duration = 6.0                # simulated seconds per run (short runs: see docs/studies.md)
    samples = 200                 # random draws (per grid point)
    seed = 1                      # seed of the random draws
    seeds = [0, 1]                # optional: simulator seeds per draw (default: one drawn)

    [grid]                        # every combination of these values
    "controller.cruise_speed" = [0.4, 0.5]

    [random]                      # drawn per sample
    "user.comfortable_speed" = { uniform = [0.5, 0.9] }
    "user.upper_arm" = { normal = [0.30, 0.02] }
    "sensors.noise_scale" = { uniform = [0.5, 2.0] }
    "obstacles.count" = { choice = [0, 1, 2] }

    [faults]                      # optional: random faults per run
    kinds = "all"                 # or a list of sim.faults.FaultKind values
    per_run = 1
    start = { uniform = [2.0, 3.0] }
    duration = { uniform = [0.5, 1.5] }

Parameter names are ``section.field`` (see :data:`PARAMETER_SECTIONS`); they are checked
when the spec is read, and applied by :mod:`intelligent_lead.studies.runner`.

Expansion is deterministic: the same spec gives the same runs in the same order, each with
a stable :attr:`RunSpec.run_id` (a hash of the run's parameters, faults and seed), which
is what lets an interrupted sweep resume without redoing finished runs.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.input_files import read_toml
from intelligent_lead.navigation.control import ControllerConfig
from intelligent_lead.navigation.safety import SafetyConfig
from intelligent_lead.sim.faults import FaultKind, FaultSpec
from intelligent_lead.sim.sensors_encoders import EncoderModelConfig
from intelligent_lead.sim.sensors_force import ForceSensorConfig
from intelligent_lead.sim.sensors_imu import ImuConfig
from intelligent_lead.sim.sensors_landmark import LandmarkConfig
from intelligent_lead.sim.sensors_laser import LaserConfig
from intelligent_lead.sim.sensors_odometry import OdometryConfig
from intelligent_lead.sim.sensors_skeleton import SkeletonCameraConfig
from intelligent_lead.sim.user import UserConfig

__all__ = [
    "EXPERIMENTS",
    "PARAMETER_SECTIONS",
    "SPECIAL_PARAMETERS",
    "Distribution",
    "DistributionKind",
    "FaultSampling",
    "RunSpec",
    "SweepSpec",
    "expand",
    "load_spec",
    "parse_spec",
    "shipped_specs",
]

ParamValue = float | str

EXPERIMENTS = ("guide-dog",)
"""Base experiments a sweep can vary."""

PARAMETER_SECTIONS: dict[str, type] = {
    "user": UserConfig,
    "laser": LaserConfig,
    "landmark": LandmarkConfig,
    "skeleton": SkeletonCameraConfig,
    "imu": ImuConfig,
    "encoders": EncoderModelConfig,
    "odometry": OdometryConfig,
    "force": ForceSensorConfig,
    "controller": ControllerConfig,
    "safety": SafetyConfig,
}
"""``section.field`` names a float field of one of these configurations."""

SPECIAL_PARAMETERS = {
    "sensors.noise_scale": "multiplies every sensor's noise standard deviations",
    "terrain.roughness": "ground roughness (sim.terrain.TerrainConfig.roughness)",
    "obstacles.count": "random cylinders placed in the room, clear of start and waypoints",
    "obstacles.radius": "their radius, m [0.25]",
    "controller.heading_kp": "heading PD proportional gain, rad/s per rad",
    "controller.heading_kd": "heading PD derivative gain",
    "controller.distance_kp": "distance PD proportional gain, m/s per m",
    "controller.distance_kd": "distance PD derivative gain",
}
"""Parameters that are not a single config field."""

_SPEC_DIR = Path(__file__).parent / "specs"
_TOP_KEYS = {"experiment", "scenario", "duration", "samples", "seed", "seeds", "grid", "random"}
_TOP_KEYS |= {"faults", "name", "description"}
_FAULT_KEYS = {"kinds", "per_run", "start", "duration", "params"}


class DistributionKind(StrEnum):
    """How a random parameter is drawn."""

    UNIFORM = "uniform"
    NORMAL = "normal"
    CHOICE = "choice"


@dataclass(frozen=True, slots=True)
class Distribution:
    """A random parameter: uniform [a, b], normal (mean, std), or a choice among values."""

    kind: DistributionKind
    values: tuple[ParamValue, ...]

    def __post_init__(self) -> None:
        if self.kind is DistributionKind.CHOICE:
            if not self.values:
                raise ConfigurationError("a choice needs at least one value")
            return
        if len(self.values) != 2 or not all(isinstance(v, int | float) for v in self.values):
            raise ConfigurationError(f"{self.kind.value} needs two numbers, got {self.values}")
        a, b = (float(v) for v in self.values)
        if not (math.isfinite(a) and math.isfinite(b)):
            raise ConfigurationError(f"{self.kind.value} bounds must be finite")
        if self.kind is DistributionKind.UNIFORM and a > b:
            raise ConfigurationError(f"uniform needs low ≤ high, got {self.values}")
        if self.kind is DistributionKind.NORMAL and b < 0:
            raise ConfigurationError(f"normal needs std ≥ 0, got {self.values}")

    def draw(self, rng: np.random.Generator) -> ParamValue:
        """One value."""
        if self.kind is DistributionKind.CHOICE:
            return self.values[int(rng.integers(len(self.values)))]
        a, b = (float(v) for v in self.values)
        if self.kind is DistributionKind.UNIFORM:
            return float(rng.uniform(a, b))
        return float(rng.normal(a, b))

    @classmethod
    def parse(cls, where: str, raw: object) -> Distribution:
        """From ``{uniform = [a, b]}``, ``{normal = [mean, std]}`` or ``{choice = [...]}``."""
        if not isinstance(raw, Mapping) or len(raw) != 1:
            raise ConfigurationError(
                f"{where}: expected one of {{uniform = [a, b]}}, {{normal = [mean, std]}}, "
                f"{{choice = [...]}}, got {raw!r}"
            )
        ((key, values),) = raw.items()
        try:
            kind = DistributionKind(key)
        except ValueError:
            raise ConfigurationError(f"{where}: unknown distribution {key!r}") from None
        if not isinstance(values, list):
            raise ConfigurationError(f"{where}: {key} needs a list")
        return cls(kind, tuple(_value(where, v) for v in values))


@dataclass(frozen=True, slots=True)
class FaultSampling:
    """Random faults per run.

    Attributes:
        kinds: the fault kinds drawn from (uniformly, without replacement per run).
        per_run: faults per run.
        start: onset distribution, s.
        duration: duration distribution, s.
        params: per kind, parameter overrides (``sim.faults`` names).
    """

    kinds: tuple[FaultKind, ...]
    per_run: int
    start: Distribution
    duration: Distribution
    params: Mapping[str, Mapping[str, ParamValue]]

    def draw(self, rng: np.random.Generator) -> tuple[FaultSpec, ...]:
        """The faults of one run."""
        idx = rng.choice(len(self.kinds), size=self.per_run, replace=False)
        out = []
        for i in sorted(int(j) for j in idx):
            kind = self.kinds[i]
            start = max(0.0, float(self.start.draw(rng)))
            duration = max(1e-3, float(self.duration.draw(rng)))
            out.append(FaultSpec(kind, start, duration, dict(self.params.get(kind.value, {}))))
        return tuple(out)


@dataclass(frozen=True, slots=True)
class RunSpec:
    """One run of a sweep: a pure description, the input of ``runner.run_one``.

    Attributes:
        experiment: base experiment name.
        scenario: scenario name or path.
        duration: simulated time, s.
        seed: the simulator's seed (also seeds the faults and the obstacle layout).
        params: parameter name → value, sorted by name.
        faults: injected faults.
        index: position in the sweep (for display; not part of the id).
    """

    experiment: str
    scenario: str
    duration: float
    seed: int
    params: tuple[tuple[str, ParamValue], ...]
    faults: tuple[FaultSpec, ...]
    index: int = 0

    @property
    def run_id(self) -> str:
        """Stable id: SHA-256 (first 16 hex digits) of everything that defines the run."""
        payload = json.dumps(self.identity(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(payload.encode()).hexdigest()[:16]

    def identity(self) -> dict[str, Any]:
        """Plain data that defines the run (everything but :attr:`index`)."""
        return {
            "experiment": self.experiment,
            "scenario": self.scenario,
            "duration": self.duration,
            "seed": self.seed,
            "params": dict(self.params),
            "faults": [f.to_dict() for f in self.faults],
        }

    def param(self, name: str, default: ParamValue) -> ParamValue:
        """A parameter's value, or ``default``."""
        return dict(self.params).get(name, default)


@dataclass(frozen=True, slots=True)
class SweepSpec:
    """A parsed sweep spec (see the module docstring)."""

    experiment: str
    scenario: str
    duration: float
    samples: int
    seed: int
    seeds: tuple[int, ...] | None
    grid: tuple[tuple[str, tuple[ParamValue, ...]], ...]
    random: tuple[tuple[str, Distribution], ...]
    faults: FaultSampling | None
    name: str = "sweep"

    def __post_init__(self) -> None:
        if self.size > MAX_SWEEP_RUNS:
            raise ConfigurationError(
                f"the spec expands to {self.size} runs; at most {MAX_SWEEP_RUNS} "
                "(split it into several sweeps)"
            )

    @property
    def size(self) -> int:
        """Number of runs the spec expands to."""
        n = self.samples * (len(self.seeds) if self.seeds else 1)
        for _, values in self.grid:
            n *= len(values)
        return n


def _value(where: str, v: object) -> ParamValue:
    if isinstance(v, bool):
        raise ConfigurationError(f"{where}: booleans are not parameter values")
    if isinstance(v, int | float):
        if not math.isfinite(float(v)):
            raise ConfigurationError(f"{where}: values must be finite")
        return float(v)
    if isinstance(v, str):
        return v
    raise ConfigurationError(f"{where}: values are numbers or strings, got {v!r}")


def _check_parameter(name: str) -> None:
    if name in SPECIAL_PARAMETERS:
        return
    section, _, fname = name.partition(".")
    cls = PARAMETER_SECTIONS.get(section)
    if cls is None or not fname:
        raise ConfigurationError(
            f"unknown parameter {name!r}: use section.field with a section of "
            f"{sorted(PARAMETER_SECTIONS)} or one of {sorted(SPECIAL_PARAMETERS)}"
        )
    numeric = {f.name for f in fields(cls) if f.type in ("float", "int", float, int)}
    if fname not in numeric:
        raise ConfigurationError(
            f"unknown parameter {name!r}: {cls.__name__} has no numeric field {fname!r} "
            f"(numeric fields: {sorted(numeric)})"
        )


def _table(raw: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = raw.get(key, {})
    if not isinstance(value, Mapping):
        raise ConfigurationError(f"[{key}] must be a table of parameter = ..., got {value!r}")
    return value


@dataclass(frozen=True, slots=True)
class _Domain:
    """The values a special parameter accepts: ``low ≤ v ≤ high`` (``low < v`` if open)."""

    low: float
    high: float
    low_open: bool = False
    integer: bool = False

    def holds(self, v: float) -> bool:
        above = v > self.low if self.low_open else v >= self.low
        return above and v <= self.high and (not self.integer or float(v).is_integer())

    def describe(self) -> str:
        kind = "an integer" if self.integer else "a number"
        return f"{kind} in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}]"


MAX_RANDOM_OBSTACLES = 1_000
"""Most random cylinders of ``obstacles.count`` (each is placed by rejection sampling)."""

_SPECIAL_DOMAINS = {
    "sensors.noise_scale": _Domain(0.0, 1e3),
    "terrain.roughness": _Domain(0.0, 10.0),
    "obstacles.count": _Domain(0.0, MAX_RANDOM_OBSTACLES, integer=True),
    "obstacles.radius": _Domain(0.0, 10.0, low_open=True),
}
"""What a special parameter's values may be: checked when the spec is read, not in a worker."""


def _check_special_value(where: str, name: str, v: ParamValue) -> None:
    domain = _SPECIAL_DOMAINS.get(name)
    if domain is None:
        return
    if isinstance(v, str) or not domain.holds(float(v)):
        raise ConfigurationError(f"{where}: {name} must be {domain.describe()}, got {v!r}")


def _check_support(where: str, dist: Distribution, domain: _Domain, what: str) -> None:
    """Every value ``dist`` can draw lies in ``domain`` (a normal: its mean does)."""
    values = dist.values if dist.kind is not DistributionKind.NORMAL else dist.values[:1]
    for v in values:
        if isinstance(v, str) or not (domain.low <= float(v) <= domain.high):
            raise ConfigurationError(
                f"{where}: values must be {what} in [{domain.low:g}, {domain.high:g}], "
                f"got {dist.kind.value} {list(dist.values)}"
            )


def _check_special_support(where: str, name: str, dist: Distribution) -> None:
    domain = _SPECIAL_DOMAINS.get(name)
    if domain is None:
        return
    if dist.kind is DistributionKind.CHOICE:
        for v in dist.values:
            _check_special_value(where, name, v)
        return
    low_high = dist.values if dist.kind is DistributionKind.UNIFORM else dist.values[:1]
    for v in low_high:
        if not domain.holds(float(v)) and not (
            domain.integer and domain.low <= float(v) <= domain.high
        ):
            raise ConfigurationError(
                f"{where}: {name} must be {domain.describe()}, got {dist.kind.value} "
                f"{list(dist.values)}"
            )


MAX_SWEEP_RUNS = 100_000
"""Most runs one spec may expand to (checked from the sizes, before anything is expanded)."""
MAX_RUN_DURATION_S = 86_400.0
"""Longest simulated run of a sweep, s."""


def parse_spec(raw: Mapping[str, Any], name: str = "sweep") -> SweepSpec:
    """Validate a parsed TOML spec; raises ConfigurationError with the offending key."""
    if not raw:
        raise ConfigurationError('the spec is empty; give at least experiment = "..."')
    unknown = set(raw) - _TOP_KEYS
    if unknown:
        raise ConfigurationError(
            f"unknown spec keys {sorted(unknown)}; allowed {sorted(_TOP_KEYS)}"
        )
    experiment = str(raw.get("experiment", "guide-dog"))
    if experiment not in EXPERIMENTS:
        raise ConfigurationError(f"unknown experiment {experiment!r}; one of {EXPERIMENTS}")
    duration = raw.get("duration", 6.0)
    samples = raw.get("samples", 1)
    seed = raw.get("seed", 0)
    for key in ("scenario", "name", "description"):
        if key in raw and not isinstance(raw[key], str):
            raise ConfigurationError(f"{key} must be a string, got {raw[key]!r}")
    spec_name = raw.get("name", name)
    bad_name = not spec_name or len(spec_name) > 100 or spec_name.startswith(".")
    if "name" in raw and (bad_name or any(c in spec_name for c in "/\\\0")):
        # The name becomes the default results file runs/sweep-NAME.sqlite.
        raise ConfigurationError(
            f"name must be a file-name-safe string (no '/', '\\', leading '.'; at most "
            f"100 characters), got {spec_name!r}"
        )
    if (
        isinstance(duration, bool)
        or not isinstance(duration, int | float)
        or not (math.isfinite(duration) and duration > 0)
    ):
        raise ConfigurationError(f"duration must be a positive number, got {duration!r}")
    if not isinstance(samples, int) or isinstance(samples, bool) or samples < 1:
        raise ConfigurationError(f"samples must be a positive integer, got {samples!r}")
    if duration > MAX_RUN_DURATION_S:
        raise ConfigurationError(f"duration must be at most {MAX_RUN_DURATION_S:g} s")
    if samples > MAX_SWEEP_RUNS:
        raise ConfigurationError(f"samples must be at most {MAX_SWEEP_RUNS}, got {samples}")
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ConfigurationError(f"seed must be a non-negative integer, got {seed!r}")
    seeds = raw.get("seeds")
    if seeds is not None and (
        not isinstance(seeds, list)
        or not seeds
        or not all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in seeds)
    ):
        raise ConfigurationError("seeds must be a non-empty list of non-negative integers")
    grid = []
    for key, values in _table(raw, "grid").items():
        _check_parameter(key)
        if not isinstance(values, list) or not values:
            raise ConfigurationError(f"grid.{key}: needs a non-empty list of values")
        grid.append((key, tuple(_value(f"grid.{key}", v) for v in values)))
        for v in grid[-1][1]:
            _check_special_value(f"grid.{key}", key, v)
    random = []
    for key, dist in _table(raw, "random").items():
        _check_parameter(key)
        if key in dict(grid):
            raise ConfigurationError(f"{key} is both in [grid] and [random]")
        random.append((key, Distribution.parse(f"random.{key}", dist)))
        _check_special_support(f"random.{key}", key, random[-1][1])
    return SweepSpec(
        experiment=experiment,
        scenario=str(raw.get("scenario", "guide_dog")),
        duration=float(duration),
        samples=samples,
        seed=seed,
        seeds=tuple(seeds) if seeds is not None else None,
        grid=tuple(sorted(grid)),
        random=tuple(sorted(random, key=lambda kv: kv[0])),
        faults=_parse_faults(raw["faults"]) if "faults" in raw else None,
        name=spec_name,
    )


def _parse_faults(raw: object) -> FaultSampling:
    if not isinstance(raw, Mapping):
        raise ConfigurationError("[faults] must be a table")
    unknown = set(raw) - _FAULT_KEYS
    if unknown:
        raise ConfigurationError(f"unknown [faults] keys {sorted(unknown)}")
    kinds_raw = raw.get("kinds", "all")
    try:
        kinds = (
            tuple(FaultKind)
            if kinds_raw == "all"
            else tuple(FaultKind(str(k)) for k in list(kinds_raw))
        )
    except (ValueError, TypeError):
        raise ConfigurationError(
            f"faults.kinds: 'all' or a list of {[k.value for k in FaultKind]}"
        ) from None
    per_run = raw.get("per_run", 1)
    if isinstance(per_run, bool) or not isinstance(per_run, int) or not 1 <= per_run <= len(kinds):
        raise ConfigurationError(f"faults.per_run must be an integer in [1, {len(kinds)}]")
    start = Distribution.parse("faults.start", raw.get("start", {"uniform": [2.0, 3.0]}))
    duration = Distribution.parse("faults.duration", raw.get("duration", {"uniform": [0.5, 1.5]}))
    for where, dist in (("faults.start", start), ("faults.duration", duration)):
        _check_support(where, dist, _Domain(0.0, MAX_RUN_DURATION_S), "seconds")
    params_raw = raw.get("params", {})
    if not isinstance(params_raw, Mapping) or not all(
        isinstance(v, Mapping) for v in params_raw.values()
    ):
        raise ConfigurationError(
            "faults.params must be a table of tables (kind = {param = value}), "
            f"got {params_raw!r}"
        )
    params = {str(k): dict(v) for k, v in params_raw.items()}
    sampling = FaultSampling(kinds, per_run, start, duration, params)
    # validate the overrides now, not inside a worker
    for kind_name, overrides in params.items():
        FaultSpec(FaultKind(kind_name), 0.0, 1.0, overrides)
    return sampling


def shipped_specs() -> list[str]:
    """Names of the spec files shipped in ``studies/specs/``."""
    return sorted(p.stem for p in _SPEC_DIR.glob("*.toml"))


def load_spec(path: Path) -> SweepSpec:
    """Read and validate a spec file (or a shipped spec by name, e.g. ``smoke``)."""
    if not path.exists() and path.suffix == "" and (_SPEC_DIR / f"{path}.toml").is_file():
        path = _SPEC_DIR / f"{path}.toml"
    return parse_spec(read_toml(path, "spec", ConfigurationError), name=path.stem)


def expand(spec: SweepSpec) -> list[RunSpec]:
    """Every run of the spec, in a deterministic order.

    For each grid point (cartesian product, sorted names) and each sample ``k``, the random
    parameters, the faults and (without ``seeds``) the simulator seed are drawn from a
    generator seeded by ``(spec.seed, k)`` — so the draws of a sample do not depend on the
    grid or on how many samples there are.
    """
    names = [n for n, _ in spec.grid]
    points: Sequence[tuple[ParamValue, ...]] = list(
        itertools.product(*(values for _, values in spec.grid))
    )
    runs: list[RunSpec] = []
    for point in points:
        for k in range(spec.samples):
            rng = np.random.default_rng([spec.seed, k])
            drawn = {name: dist.draw(rng) for name, dist in spec.random}
            faults = spec.faults.draw(rng) if spec.faults is not None else ()
            own_seed = int(rng.integers(2**31 - 1))
            params = {**dict(zip(names, point, strict=True)), **drawn}
            for sim_seed in spec.seeds or (own_seed,):
                runs.append(
                    RunSpec(
                        experiment=spec.experiment,
                        scenario=spec.scenario,
                        duration=spec.duration,
                        seed=sim_seed,
                        params=tuple(sorted(params.items())),
                        faults=faults,
                        index=len(runs),
                    )
                )
    return runs
