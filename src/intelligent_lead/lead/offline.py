"""Offline lead outputs from a CSV log: the library behind ``ilead lead`` (docs/lead.md).

Two input forms, told apart by the header:

- **wrist form** (has ``wrist_x``): ``t``, then ``head_*``, ``left_shoulder_*``,
  ``right_shoulder_*``, ``torso_*``, ``wrist_*`` (``_x _y _z``; m, lead_base, z up). Each
  row is computed on its own by :func:`~intelligent_lead.lead.outputs.compute_outputs`.
- **sensor form** (has ``enc_1``): ``t``, the skeleton groups as above (no wrist),
  ``enc_1 … enc_8`` (integer counts), ``gyr_x gyr_y gyr_z`` (rad/s) and ``acc_x acc_y
  acc_z`` (m/s², specific force) in lead_sensor, optionally ``attached`` (0/1) and
  ``trim`` (1 = pressed). A row may carry any subset; each complete group becomes a
  message for :class:`~intelligent_lead.lead.pipeline.LeadPipeline`, and outputs are
  written on a fixed grid of ``rate`` Hz.

A missing joint is an empty cell. A row that cannot be read (bad number, half a group,
wrong cell count, time out of order beyond the reorder window) is reported with its line
number in :attr:`OfflineResult.errors` and produces no messages: nothing is dropped
silently. Blank lines and ``#`` comment lines are not rows; the text may be UTF-8 (with or
without a byte-order mark) or UTF-16, with any line ending
(:func:`~intelligent_lead.input_files.csv_rows`).
"""

from __future__ import annotations

import csv
import math
from collections.abc import Iterable
from dataclasses import dataclass
from enum import Enum
from pathlib import Path

import numpy as np

from intelligent_lead.errors import IntelligentLeadError, LogFormatError
from intelligent_lead.input_files import check_sample_interval, csv_rows
from intelligent_lead.lead.outputs import ArmLengths, OutputConfig, OutputValues, compute_outputs
from intelligent_lead.lead.pipeline import LeadPipeline, LeadPipelineConfig
from intelligent_lead.messages import (
    LEAD_OUTPUT_VALUES,
    EncoderReading,
    ForceReading,
    GateReason,
    ImuSample,
    InputMessage,
    Joint,
    SkeletonFrame,
    TrimPressed,
)

__all__ = [
    "OUTPUT_COLUMNS",
    "CsvForm",
    "OfflineResult",
    "OutputRow",
    "RowError",
    "process_csv",
    "write_output_csv",
]

OUTPUT_COLUMNS = ("t", *LEAD_OUTPUT_VALUES[:3], "gate", *LEAD_OUTPUT_VALUES[3:], "reason")
"""Columns of the output CSV, in order."""

_SKELETON_NAMES = ("head", "left_shoulder", "right_shoulder", "torso")
_SKELETON = {
    "head": Joint.HEAD,
    "left_shoulder": Joint.LEFT_SHOULDER,
    "right_shoulder": Joint.RIGHT_SHOULDER,
    "torso": Joint.TORSO,
}
_N_ENCODERS = 8
MAX_ENCODER_COUNT = 2**31 - 1
"""Largest |count| of an encoder cell (a 32-bit counter register); beyond it the row is bad."""
MAX_GYRO_RAD_S = 100.0
"""Largest plausible |angular rate| of a gyro cell (MEMS gyros saturate near 35 rad/s)."""
MAX_ACCEL_M_S2 = 2_000.0
"""Largest plausible |specific force| of an accelerometer cell (about 200 g)."""
MAX_ROW_GAP_S = 60.0
"""Largest time step between consecutive rows of the sensor form: beyond it the row is
refused (outputs are generated at the output rate across a gap, so a jump of 10⁹ s
would otherwise mean 10¹⁰ output rows)."""
MAX_COORDINATE_M = 100.0
"""Largest magnitude of a skeleton or wrist coordinate (lead_base frame, m)."""
_AXES = ("x", "y", "z")
_KNOWN = {
    "t",
    "attached",
    "trim",
    *(f"{g}_{a}" for g in (*_SKELETON_NAMES, "wrist", "gyr", "acc") for a in _AXES),
    *(f"enc_{k}" for k in range(1, 9)),
}


class CsvForm(Enum):
    """Which input form a CSV has."""

    WRIST = "wrist"
    SENSORS = "sensors"


@dataclass(frozen=True, slots=True)
class RowError:
    """A row that was not used: 1-based ``line`` of the file and why."""

    line: int
    message: str


@dataclass(frozen=True, slots=True)
class OutputRow:
    """One output line (see :data:`OUTPUT_COLUMNS`); angles rad, lengths m."""

    t: float
    user_distance: float
    speed_command: float
    turn_command: float
    gate: bool
    theta_v: float
    theta_h: float
    theta_e: float
    shoulder_wrist: float
    reason: GateReason


@dataclass(frozen=True, slots=True)
class OfflineResult:
    """Outputs, the rows that were refused, and how many rows were read."""

    form: CsvForm
    rows: tuple[OutputRow, ...]
    errors: tuple[RowError, ...]
    rows_read: int
    late_dropped: int = 0


class _RowReader:
    """Parses the cells of one row by column name."""

    def __init__(self, header: list[str]) -> None:
        self.index = {name.strip(): k for k, name in enumerate(header)}
        self.width = len(header)

    def has(self, name: str) -> bool:
        return name in self.index

    def cell(self, row: list[str], name: str) -> str:
        k = self.index.get(name)
        return "" if k is None else row[k].strip()

    def number(self, row: list[str], name: str) -> float | None:
        text = self.cell(row, name)
        if text == "":
            return None
        value = float(text)
        if not math.isfinite(value):
            raise ValueError(f"{name} is not finite: {text!r}")
        if name[:-2] in _COORDINATE_GROUPS and abs(value) > MAX_COORDINATE_M:
            raise ValueError(f"{name} = {text} is more than {MAX_COORDINATE_M:g} m away")
        return value

    def vector(self, row: list[str], names: list[str]) -> np.ndarray | None:
        values = [self.number(row, n) for n in names]
        present = [v is not None for v in values]
        if not any(present):
            return None
        if not all(present):
            missing = [n for n, p in zip(names, present, strict=True) if not p]
            raise ValueError(f"incomplete group, missing {', '.join(missing)}")
        return np.array(values, dtype=np.float64)

    def point(self, row: list[str], prefix: str) -> np.ndarray | None:
        return self.vector(row, [f"{prefix}_{ax}" for ax in "xyz"])


_COORDINATE_GROUPS = frozenset({*_SKELETON_NAMES, "wrist"})


def _check_header(path: Path, header: list[str], form: CsvForm) -> None:
    """Refuse a header with unknown names or an incomplete column group (misspelt names
    would otherwise read as "no skeleton" on every row)."""
    # An unnamed column (a trailing comma on every line, as spreadsheets export) is not
    # read, as in the other CSV readers.
    names = [c.strip() for c in header if c.strip()]
    unknown = [c for c in names if c not in _KNOWN]
    if unknown:
        raise LogFormatError(f"{path}: unknown column(s) {', '.join(unknown)}")
    if len(set(names)) != len(names):
        dup = sorted({c for c in names if names.count(c) > 1})
        raise LogFormatError(f"{path}: repeated column(s) {', '.join(dup)}")
    required = ["wrist"] if form is CsvForm.WRIST else ["gyr", "acc"]
    if form is CsvForm.SENSORS:
        encoders = [f"enc_{k}" for k in range(1, 9)]
        missing_enc = [c for c in encoders if c not in names]
        if missing_enc:
            raise LogFormatError(f"{path}: missing column(s) {', '.join(missing_enc)}")
    present = [g for g in _SKELETON_NAMES if any(f"{g}_{a}" in names for a in _AXES)]
    if not present:
        raise LogFormatError(
            f"{path}: no skeleton columns ({', '.join(g + '_x/y/z' for g in _SKELETON_NAMES)}); "
            "every row would have no skeleton"
        )
    groups = required + present
    missing = [f"{g}_{a}" for g in groups for a in _AXES if f"{g}_{a}" not in names]
    if missing:
        raise LogFormatError(f"{path}: missing column(s) {', '.join(missing)}")


def _output_row(t: float, v: OutputValues) -> OutputRow:
    return OutputRow(
        t,
        v.user_distance,
        v.speed_command,
        v.turn_command,
        v.gate_open,
        v.theta_v,
        v.theta_h,
        v.theta_e,
        v.shoulder_wrist,
        v.reason,
    )


def _wrist_rows(
    rows: Iterable[tuple[int, list[str]]],
    reader: _RowReader,
    arms: ArmLengths,
    output: OutputConfig,
) -> tuple[list[OutputRow], list[RowError], int]:
    out: list[OutputRow] = []
    errors: list[RowError] = []
    n = 0
    nan = math.nan
    for line, row in rows:
        n += 1
        try:
            if len(row) != reader.width:
                raise ValueError(f"{len(row)} cells, header has {reader.width}")
            t = reader.number(row, "t")
            if t is None:
                raise ValueError("empty t")
            points = {name: reader.point(row, name) for name in _SKELETON}
            wrist = reader.point(row, "wrist")
        except ValueError as exc:
            errors.append(RowError(line, str(exc)))
            continue
        sl, sr, torso = points["left_shoulder"], points["right_shoulder"], points["torso"]
        if sl is None or sr is None or torso is None:
            out.append(
                OutputRow(t, nan, 0.0, 0.0, False, nan, nan, nan, nan, GateReason.NO_SKELETON)
            )
            continue
        if wrist is None:
            distance = float(np.linalg.norm(sl + sr + torso)) / 3.0  # (4.9)
            out.append(
                OutputRow(t, distance, 0.0, 0.0, False, nan, nan, nan, nan, GateReason.NO_WRIST)
            )
            continue
        out.append(_output_row(t, compute_outputs(wrist, sl, sr, torso, arms, None, output)))
    return out, errors, n


def _sensor_messages(reader: _RowReader, row: list[str], t: float) -> list[InputMessage]:
    msgs: list[InputMessage] = []
    joints = {}
    for name, joint in _SKELETON.items():
        p = reader.point(row, name)
        if p is not None:
            joints[joint] = p
    enc = [reader.cell(row, f"enc_{k}") for k in range(1, _N_ENCODERS + 1)]
    if any(enc):
        if not all(enc):
            raise ValueError("incomplete encoder group enc_1..enc_8")
        msgs.append(EncoderReading(t, np.array(_counts(enc), dtype=np.int64)))
    gyr = reader.vector(row, ["gyr_x", "gyr_y", "gyr_z"])
    acc = reader.vector(row, ["acc_x", "acc_y", "acc_z"])
    if (gyr is None) != (acc is None):
        raise ValueError("IMU needs both gyr_* and acc_*")
    if gyr is not None and float(np.max(np.abs(gyr))) > MAX_GYRO_RAD_S:
        raise ValueError(f"gyro beyond {MAX_GYRO_RAD_S:g} rad/s: {gyr.tolist()}")
    if acc is not None and float(np.max(np.abs(acc))) > MAX_ACCEL_M_S2:
        raise ValueError(f"accelerometer beyond {MAX_ACCEL_M_S2:g} m/s²: {acc.tolist()}")
    if gyr is not None and acc is not None:
        msgs.append(ImuSample(t, gyr, acc))
    if joints:
        msgs.append(SkeletonFrame(t, joints))
    attached = reader.cell(row, "attached")
    if attached:
        if attached not in ("0", "1"):
            raise ValueError(f"attached must be 0 or 1, got {attached!r}")
        msgs.append(ForceReading(t, 0.0, attached == "1"))
    trim = reader.cell(row, "trim")
    if trim:
        if trim not in ("0", "1"):
            raise ValueError(f"trim must be 0 or 1, got {trim!r}")
        if trim == "1":
            msgs.append(TrimPressed(t))
    return msgs


def _counts(cells: list[str]) -> list[int]:
    """Encoder cells as integers within a 32-bit counter (10²³ is a bad row, not an overflow)."""
    counts = []
    for k, text in enumerate(cells, start=1):
        value = int(text)
        if abs(value) > MAX_ENCODER_COUNT:
            shown = text if len(text) <= 24 else text[:21] + "..."
            raise ValueError(f"enc_{k} = {shown} is beyond a 32-bit counter")
        counts.append(value)
    return counts


def _sensor_rows(
    rows: Iterable[tuple[int, list[str]]],
    reader: _RowReader,
    config: LeadPipelineConfig,
    rate: float,
) -> tuple[list[OutputRow], list[RowError], int, int]:
    pipe = LeadPipeline(config)
    out: list[OutputRow] = []
    errors: list[RowError] = []
    n = 0
    step = 1.0 / rate
    next_k: int | None = None
    t0 = 0.0
    last_t: float | None = None

    def emit_until(limit: float) -> None:
        nonlocal next_k
        while next_k is not None and t0 + next_k * step <= limit + 1e-12:
            g = t0 + next_k * step
            o = pipe.output(g)
            out.append(
                OutputRow(
                    g,
                    o.user_distance,
                    o.speed_command,
                    o.turn_command,
                    o.gate_open,
                    o.theta_v,
                    o.theta_h,
                    o.theta_e,
                    o.shoulder_wrist,
                    o.reason,
                )
            )
            next_k += 1

    for line, row in rows:
        n += 1
        try:
            if len(row) != reader.width:
                raise ValueError(f"{len(row)} cells, header has {reader.width}")
            t = reader.number(row, "t")
            if t is None:
                raise ValueError("empty t")
            msgs = _sensor_messages(reader, row, t)
        except (ValueError, ArithmeticError, IntelligentLeadError) as exc:
            errors.append(RowError(line, str(exc)))
            continue
        if last_t is not None and t - last_t > MAX_ROW_GAP_S:
            errors.append(
                RowError(
                    line, f"t = {t} jumps {t - last_t:.6g} s ahead (at most {MAX_ROW_GAP_S:g})"
                )
            )
            continue
        if next_k is None:
            t0, next_k = t, 0
        late_before = pipe.stats.total_late_dropped
        for m in msgs:
            pipe.handle(m)
        if pipe.stats.total_late_dropped > late_before:
            errors.append(RowError(line, f"t = {t} is older than the reorder window (late drop)"))
        last_t = t if last_t is None else max(last_t, t)
        emit_until(last_t - config.reorder_window)
    if last_t is not None:
        emit_until(last_t)
    return out, errors, n, pipe.stats.total_late_dropped


def _times(body: Iterable[tuple[int, list[str]]], reader: _RowReader) -> list[float]:
    """The finite ``t`` cells of the rows, in file order (others are left out)."""
    times = []
    for _, row in body:
        try:
            t = float(reader.cell(row, "t")) if len(row) == reader.width else math.nan
        except ValueError:
            continue
        if math.isfinite(t):
            times.append(t)
    return times


def process_csv(
    path: Path,
    config: LeadPipelineConfig | None = None,
    rate: float = 30.0,
) -> OfflineResult:
    """Read a lead CSV (either form) and compute the outputs.

    Args:
        path: the CSV file.
        config: arms, handedness and pipeline parameters (the wrist form uses arms and
            ``output`` only).
        rate: output rate of the sensor form, Hz.

    Raises:
        LogFormatError: unreadable file, no header, or neither ``wrist_x`` nor ``enc_1``.
    """
    cfg = config if config is not None else LeadPipelineConfig()
    if not (math.isfinite(rate) and rate > 0):
        raise LogFormatError(f"output rate must be positive, got {rate}")
    lines = csv_rows(path, "lead CSV", LogFormatError)
    if not lines:
        raise LogFormatError(f"{path} is empty (no header)")
    header = lines[0][1]
    reader = _RowReader(header)
    if not reader.has("t"):
        raise LogFormatError(f"{path}: header has no 't' column")
    body = lines[1:]
    if not body:
        raise LogFormatError(f"{path}: no data rows")
    if reader.has("wrist_x"):
        _check_header(path, header, CsvForm.WRIST)
        rows, errors, n = _wrist_rows(body, reader, cfg.arms, cfg.output)
        result = OfflineResult(CsvForm.WRIST, tuple(rows), tuple(errors), n)
    elif reader.has("enc_1"):
        _check_header(path, header, CsvForm.SENSORS)
        # Outputs are generated at ``rate`` across the rows' time span: a clock in ms read
        # as seconds would mean ``rate`` × 1000 outputs per second of recording.
        check_sample_interval(path, _times(body, reader), error=LogFormatError)
        srows, errors, n, late = _sensor_rows(body, reader, cfg, rate)
        result = OfflineResult(CsvForm.SENSORS, tuple(srows), tuple(errors), n, late)
    else:
        raise LogFormatError(
            f"{path}: header has neither wrist_x (wrist form) nor enc_1 (sensor form)"
        )
    if len(result.errors) >= result.rows_read:
        first = result.errors[0]
        raise LogFormatError(
            f"{path}: every one of the {result.rows_read} row(s) is bad "
            f"(first, line {first.line}: {first.message})"
        )
    return result


def _fmt(value: float) -> str:
    return "nan" if math.isnan(value) else f"{value + 0.0:.9g}"  # + 0.0: no "-0"


def write_output_csv(path: Path, rows: Iterable[OutputRow]) -> None:
    """Write outputs with :data:`OUTPUT_COLUMNS` (gate 1/0; NaN written as ``nan``)."""
    from intelligent_lead.atomic import atomic_write

    with atomic_write(path, "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(OUTPUT_COLUMNS)
        for r in rows:
            writer.writerow(
                [
                    _fmt(r.t),
                    _fmt(r.user_distance),
                    _fmt(r.speed_command),
                    _fmt(r.turn_command),
                    "1" if r.gate else "0",
                    _fmt(r.theta_v),
                    _fmt(r.theta_h),
                    _fmt(r.theta_e),
                    _fmt(r.shoulder_wrist),
                    r.reason.value,
                ]
            )
