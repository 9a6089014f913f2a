"""Shared validation of the ``ilead`` commands' options (one table for every command).

Every command's parameters go through :func:`check_parameters` before its body runs (the
wrapper in :mod:`intelligent_lead.cli.guard` applies it): a float option must be finite
unless :data:`RULES` says otherwise, and an option whose name is in :data:`RULES` must
lie in the stated range. The table is keyed by parameter name, so an option means the
same thing, with the same bounds, in every command that has it.

The limits bound the work a command can be asked to do (see docs/cli.md, "Limits").
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from intelligent_lead.errors import InvalidInputError

__all__ = [
    "MAX_BEAMS",
    "MAX_CONTROL_RATE_HZ",
    "MAX_DURATION_S",
    "MAX_SEED",
    "OUTPUT_PARAMETERS",
    "RULES",
    "Bound",
    "check_beam_count",
    "check_columns_unique",
    "check_inputs",
    "check_output_file",
    "check_outputs",
    "check_parameters",
]

MAX_SEED = 2**63 - 1
"""Largest seed (numpy's generators take any non-negative integer; this keeps it 64-bit)."""
MAX_DURATION_S = 86_400.0
"""Longest simulated or live run a command accepts: one day."""
MAX_CONTROL_RATE_HZ = 1_000.0
"""Fastest control or output rate (the thesis's loop runs at 20 Hz, its IMU at 100 Hz)."""
MAX_BEAMS = 10_000
"""Most beams of a simulated laser scan (a Hokuyo UTM-30LX has 1081)."""


@dataclass(frozen=True)
class Bound:
    """An allowed range ``low (<|≤) value (<|≤) high``; None = unbounded on that side."""

    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    def holds(self, value: float) -> bool:
        """True when ``value`` is finite and inside the range."""
        if not math.isfinite(value):
            return False
        if self.low is not None and (value <= self.low if self.low_open else value < self.low):
            return False
        return not (
            self.high is not None and (value >= self.high if self.high_open else value > self.high)
        )

    def describe(self) -> str:
        """``"a number in (0, 1000]"`` and the like."""
        kind = "an integer" if self.integer else "a finite number"
        if self.integer:
            return (
                kind
                + Bound(self.low, self.high, self.low_open, self.high_open).describe()[
                    len("a finite number") :
                ]
            )
        if self.low is not None and self.high is not None:
            left = "(" if self.low_open else "["
            right = ")" if self.high_open else "]"
            return f"{kind} in {left}{self.low:g}, {self.high:g}{right}"
        if self.low is not None:
            return f"{kind} {'>' if self.low_open else '≥'} {self.low:g}"
        if self.high is not None:
            return f"{kind} {'<' if self.high_open else '≤'} {self.high:g}"
        return kind


def _positive(high: float | None = None) -> Bound:
    return Bound(0.0, high, low_open=True)


def _count(low: int, high: int) -> Bound:
    return Bound(float(low), float(high), integer=True)


_ANGLE_DEG = Bound(-720.0, 720.0)
_STD = _positive(1e6)

RULES: Mapping[str, Bound] = {
    # seeds and counts
    "seed": Bound(0.0, None, integer=True),
    "seeds": _count(1, 10_000),
    "workers": _count(1, 1024),
    "decimate": _count(1, 1_000_000),
    "align_samples": _count(1, 1_000_000),
    "port": _count(0, 65_535),
    "foxglove": _count(0, 65_535),  # a WebSocket port
    "sample": _count(0, 1_000_000),
    # rates, speeds, tolerances
    # at least one tick a day: a slower clock puts tick stamps beyond a log's 32-bit seconds
    "rate": Bound(1.0 / MAX_DURATION_S, MAX_CONTROL_RATE_HZ),
    "speed": _positive(100.0),
    "tolerance": Bound(0.0, None),
    "max_speed": _positive(10.0),
    # durations (s)
    "duration": _positive(MAX_DURATION_S),
    "max_duration": _positive(MAX_DURATION_S),
    "timeout": _positive(MAX_DURATION_S),
    "align_seconds": _positive(3_600.0),
    "tau_acc": Bound(0.01, 3_600.0),  # below a sample period the filter is meaningless
    "tau_mag": Bound(0.01, 3_600.0),
    "onset": Bound(0.0, MAX_DURATION_S),
    "fault_duration": _positive(MAX_DURATION_S),
    # noise and standard deviations
    "gyro_noise": _STD,
    "accel_noise": _STD,
    "mag_noise": _STD,
    "position_std": _STD,
    "height_std": _STD,
    "velocity_std": _STD,
    "yaw_std_deg": _positive(180.0),
    "max_dop": _positive(1e3),
    # angles (degrees)
    "yaw_deg": _ANGLE_DEG,
    "declination_deg": Bound(-180.0, 180.0),
    "laser_fov": _positive(360.0),
    "laser_step": _positive(360.0),
    # lengths (m)
    "upper_arm": _positive(2.0),
    "forearm": _positive(2.0),
    "robot_radius": _positive(10.0),
    "laser_range": _positive(1_000.0),
    "reference_length": _positive(1e6),
}
"""Bounds by parameter name, shared by every command that has the parameter."""

OUTPUT_PARAMETERS = frozenset({"output", "out", "json_out", "markdown_out"})
"""Parameters naming something a command writes; never allowed to resolve to an input."""


def option_label(name: str, opts: Mapping[str, str]) -> str:
    """How the user spelt parameter ``name`` (``--seed``), from the command's options."""
    return opts.get(name, "--" + name.replace("_", "-"))


def _numbers(value: object) -> list[float]:
    if isinstance(value, bool):
        return []
    if isinstance(value, int | float):
        return [float(value)]
    if isinstance(value, list | tuple):
        return [float(v) for v in value if isinstance(v, int | float) and not isinstance(v, bool)]
    return []


def check_parameters(values: Mapping[str, object], opts: Mapping[str, str]) -> None:
    """Check a command's parsed parameters against :data:`RULES`; finite floats always.

    Raises:
        InvalidInputError: naming the option as the user spelt it.
    """
    for name, value in values.items():
        numbers = _numbers(value)
        if not numbers:
            continue
        rule = RULES.get(name)
        for v in numbers:
            if rule is not None and not rule.holds(v):
                raise InvalidInputError(
                    f"{option_label(name, opts)} must be {rule.describe()}, got {value!r}"
                )
            if not math.isfinite(v):
                raise InvalidInputError(f"{option_label(name, opts)} must be finite, got {value!r}")
        if isinstance(value, int) and not isinstance(value, bool) and abs(value) > MAX_SEED:
            raise InvalidInputError(f"{option_label(name, opts)} is out of range: {value}")


_OUTPUT_FILES = ("output", "json_out", "markdown_out", "demo")
"""Parameters naming a file a command writes (``demo`` is written, then read); ``out`` is a
folder for some commands and a file for ``ilead sweep SPEC``, which checks it itself."""
_PATH_STRINGS = ("scenario", "robot", "target")
"""String parameters that may name a file (a shipped name otherwise)."""


def check_inputs(values: Mapping[str, object], opts: Mapping[str, str], ctx: Any = None) -> None:
    """Refuse a path parameter naming a FIFO, a device or a socket, or (inputs and
    outputs) a loop of symbolic links, or a file written as a folder, before any work.

    Reading one would block for ever (a FIFO) or never end (``/dev/zero``); writing the
    ``--demo`` file there would block too. A symbolic-link loop cannot be opened, and
    resolving it raised ``RuntimeError`` (a traceback) in the output checks. ``imu.csv/``
    names a folder (``open`` refuses it: not a directory), though ``Path`` reads it as the
    file ``imu.csv``.

    Raises:
        InvalidInputError: naming the option and what the path is.
    """
    from intelligent_lead.cli.typed import written_as_folder
    from intelligent_lead.input_files import special_file_kind, symlink_loop

    for name, value in values.items():
        if not isinstance(value, Path) and not (name in _PATH_STRINGS and isinstance(value, str)):
            continue
        typed = written_as_folder(name, ctx) if isinstance(value, Path) else None
        if typed is not None and Path(value).is_file():
            raise InvalidInputError(
                f"{option_label(name, opts)} {typed}: ends with '/', which names a folder, "
                f"but {value} is a file"
            )
        if str(value) and symlink_loop(value):
            raise InvalidInputError(
                f"{option_label(name, opts)} {value}: is a loop of symbolic links "
                "(or lies below one), not a file or folder"
            )
        if name in OUTPUT_PARAMETERS:
            continue
        kind = special_file_kind(value) if str(value) else None
        if kind is not None:
            raise InvalidInputError(
                f"{option_label(name, opts)} {value}: is {kind}, not a regular file"
            )


def input_paths(values: Mapping[str, object]) -> list[Path]:
    """The path parameters of a command that name inputs (not its outputs)."""
    written = OUTPUT_PARAMETERS | set(_OUTPUT_FILES)
    found = [v for k, v in values.items() if k not in written and isinstance(v, Path)]
    # A string naming an existing file is an input; "report", "guide_robot" are names.
    found += [
        Path(v)
        for k, v in values.items()
        if k in _PATH_STRINGS and isinstance(v, str) and v and Path(v).is_file()
    ]
    return found


def protected_files(values: Mapping[str, object]) -> list[Path]:
    """The files no output of the command may replace: its input files.

    Input folders are not searched: a log's folder is refused as an output place as a
    whole (``replay``), a BARN folder's worlds by name (``navigate-benchmark``), and a
    file the user wrote there before (``--json DEV/summary.json``) may be written again.
    """
    files: list[Path] = []
    for path in input_paths(values):
        try:
            if path.is_file():
                files.append(path)
        except (OSError, ValueError):
            continue  # reported by the command when it reads the input
    return files


def check_output_file(path: Path, label: str, typed: str | None = None) -> None:
    """Refuse, before any work, an output file that cannot be written where it is named.

    ``typed`` is the option's text when the user wrote it as a folder (``newdir/``, which
    ``Path`` reads as ``newdir``): an output file is named by its own name, never by the
    folder it goes into. Missing parent folders are fine (the write creates them); a
    parent that is a file, a target that is a folder, a FIFO or a device is not.

    Raises:
        OutputError: naming the option and the path.
    """
    from intelligent_lead.atomic import check_output_path
    from intelligent_lead.errors import OutputError

    if str(path) == "-":
        raise OutputError(
            f"{label} -: the output is not written to standard output; give a file name"
        )
    if typed is not None:
        example = os.path.join(os.path.normpath(typed), "NAME")
        raise OutputError(
            f"{label} {typed}: a name ending in '/' (or '/.', '/..') is a folder; {label} "
            f"takes the name of the file to write (e.g. {example})"
        )
    check_output_path(path)


def check_outputs(values: Mapping[str, object], opts: Mapping[str, str], ctx: Any = None) -> None:
    """Refuse an output file that cannot be written (:func:`check_output_file`) or an
    output parameter that resolves to one of the command's input paths."""
    from intelligent_lead.atomic import refuse_overwriting_inputs
    from intelligent_lead.cli.typed import written_as_folder

    outputs = [v for k, v in values.items() if k in OUTPUT_PARAMETERS and isinstance(v, Path)]
    for name in _OUTPUT_FILES:
        target = values.get(name)
        if isinstance(target, Path):  # before any work
            typed = written_as_folder(name, ctx)
            check_output_file(target, option_label(name, opts), typed)
    # --demo is written, then read: it must not be the output either.
    demo = values.get("demo")
    inputs = input_paths(values) + ([demo] if isinstance(demo, Path) else [])
    if outputs and inputs:
        refuse_overwriting_inputs(outputs, inputs)
    # Two different outputs that are one file would let the second clobber the first.
    if len(outputs) > 1:
        refuse_overwriting_inputs(outputs[1:], outputs[:1])


def check_beam_count(fov_deg: float, step_deg: float) -> int:
    """Beams of a scan of ``fov_deg`` at ``step_deg``; at most :data:`MAX_BEAMS`.

    Raises:
        InvalidInputError: the step is not below the field of view or gives too many beams.
    """
    if not (0 < step_deg < fov_deg <= 360):
        raise InvalidInputError(
            f"need 0 < --laser-step < --laser-fov ≤ 360, got step {step_deg:g}, fov {fov_deg:g}"
        )
    beams = math.floor(fov_deg / step_deg) + 1
    if beams > MAX_BEAMS:
        raise InvalidInputError(
            f"--laser-fov {fov_deg:g} / --laser-step {step_deg:g} gives {beams} beams; "
            f"at most {MAX_BEAMS}"
        )
    return beams


MAX_GYRO_RAD_S = 100.0
"""Largest plausible angular rate (MEMS gyros saturate near 35 rad/s = 2000 °/s)."""
MAX_ACCEL_M_S2 = 2_000.0
"""Largest plausible specific force (≈ 200 g; MEMS accelerometers saturate far below)."""


def imu_rows_in_range(data: Any) -> Any:
    """Mask of IMU rows ``t, gyr×3, acc×3[, mag×3]`` that are finite and physically possible.

    A gyro of 10³⁰⁰ rad/s is not a measurement; such rows are skipped and counted like
    NaN rows instead of overflowing the quaternion integration. So is a magnetometer
    reading of exactly zero on every axis.
    """
    import numpy as np

    finite = np.all(np.isfinite(data), axis=1)
    with np.errstate(invalid="ignore", over="ignore"):
        gyro_ok = np.all(np.abs(data[:, 1:4]) <= MAX_GYRO_RAD_S, axis=1)
        accel_ok = np.all(np.abs(data[:, 4:7]) <= MAX_ACCEL_M_S2, axis=1)
        # A magnetometer reading exactly (0, 0, 0) is a disconnected sensor, not a field.
        mag_ok = (
            np.all(np.abs(data[:, 7:]) <= 1e9, axis=1) & np.any(data[:, 7:] != 0, axis=1)
            if data.shape[1] > 7
            else True
        )
        time_ok = np.abs(data[:, 0]) <= 1e10
    return finite & gyro_ok & accel_ok & mag_ok & time_ok


def refuse_overwriting_map(output: Path, map_yaml: Path) -> None:
    """Refuse an output that is a map's YAML or the image it names (both are inputs)."""
    from intelligent_lead.atomic import refuse_overwriting_inputs

    inputs = [map_yaml]
    try:
        import yaml

        meta = yaml.safe_load(map_yaml.read_text(encoding="utf-8"))
        if isinstance(meta, dict) and isinstance(meta.get("image"), str):
            inputs.append(map_yaml.parent / meta["image"])
    except (OSError, UnicodeDecodeError, ValueError, yaml.YAMLError):
        pass  # the map loader reports an unreadable map
    refuse_overwriting_inputs([output], inputs)


def check_columns_unique(path: Path, header: list[str]) -> None:
    """Refuse a CSV header that names a column twice (which one would be read?).

    Raises:
        LogFormatError: naming the repeated columns and their positions (1-based).
    """
    from intelligent_lead.errors import LogFormatError

    seen: dict[str, list[int]] = {}
    for k, name in enumerate(header, start=1):
        seen.setdefault(name, []).append(k)
    repeated = {n: at for n, at in seen.items() if len(at) > 1 and n}
    if repeated:
        described = "; ".join(
            f"{n} (columns {', '.join(str(k) for k in at)})" for n, at in repeated.items()
        )
        raise LogFormatError(f"{path}: repeated column(s) {described}")


def describe_missing_input(path: Path) -> str:
    """Why ``path`` cannot be read as an input file: missing, a folder, or below a file."""
    if path.is_dir():
        return f"{path} is a directory, not a file"
    if any(parent.exists() and not parent.is_dir() for parent in path.parents):
        return f"{path}: a parent of it is a file, not a folder"
    return f"{path} does not exist"
