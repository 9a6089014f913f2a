"""``ilead ahrs``: estimate the attitude over an IMU CSV file.

Models: ``robust`` (default, :mod:`intelligent_lead.estimation.ahrs_robust`: gyro
strapdown, accelerometer low-passed in an almost-inertial frame, separate heading,
gyro-bias estimation at rest and in motion, magnetic disturbance rejection) and
``thesis`` (the quaternion EKF of thesis §2.4, (2.10)–(2.15), unchanged).

Input columns: ``t`` (s), ``gyr_x gyr_y gyr_z`` (body; ``--gyro-unit`` rad/s or deg/s),
``acc_x acc_y acc_z`` (specific force; ``--acc-unit`` m/s2 or g), optional
``mag_x mag_y mag_z`` (any unit). The sampling rate comes from ``t``. Output columns
exactly ``t qw qx qy qz roll pitch yaw`` (attitude of the body in the chosen navigation
frame, rad), one row per valid input sample. Rows with a NaN/inf (or a cell that is not a
number) are skipped and counted. UTF-8 (with or without a byte-order mark) or UTF-16 text,
any line ending, quoted cells, blank lines and ``#`` comment lines are read as such.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path
from typing import Any

import typer

__all__ = ["register"]

_REQUIRED = ("t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z")
_MAG = ("mag_x", "mag_y", "mag_z")
OUTPUT_COLUMNS = ("t", "qw", "qx", "qy", "qz", "roll", "pitch", "yaw")
_GYRO_UNITS = {"rad/s": 1.0, "deg/s": 3.141592653589793 / 180.0}
_ACC_UNITS = {"m/s2": 1.0, "g": 9.80665}
_MODELS = ("robust", "thesis")


def _fail(message: str) -> typer.Exit:
    from intelligent_lead.cli.guard import one_line

    typer.echo(f"error: {one_line(message)}", err=True)
    return typer.Exit(code=2)


def ahrs(
    input_csv: Path | None = typer.Argument(
        None, help="IMU CSV (t, gyr_*, acc_*, optional mag_*); not needed with --demo."
    ),
    output: Path | None = typer.Option(None, "-o", "--output", help="Output CSV."),
    frame: str = typer.Option("ned", "--frame", help="Navigation frame: ned or enu."),
    model: str = typer.Option(
        "robust", "--model", help="robust (default) or thesis (the EKF of thesis §2.4)."
    ),
    gyro_unit: str = typer.Option("rad/s", "--gyro-unit", help="Gyro unit: rad/s or deg/s."),
    acc_unit: str = typer.Option("m/s2", "--acc-unit", help="Accelerometer unit: m/s2 or g."),
    no_mag: bool = typer.Option(
        False, "--no-mag", help="Ignore mag_* columns (6-D mode: heading relative, drifts)."
    ),
    gyro_noise: float = typer.Option(
        0.01, "--gyro-noise", help="thesis model: gyro noise, rad/s per sample."
    ),
    accel_noise: float = typer.Option(
        0.05, "--accel-noise", help="thesis model: accel noise, m/s² per sample."
    ),
    mag_noise: float = typer.Option(
        0.01, "--mag-noise", help="thesis model: normalised magnetometer noise."
    ),
    estimate_bias: bool = typer.Option(
        True, "--estimate-bias/--no-estimate-bias", help="Estimate the gyro bias (default on)."
    ),
    align_samples: int = typer.Option(
        10, "--align-samples", help="thesis model: samples for the alignment."
    ),
    tau_acc: float = typer.Option(
        3.0,
        "--tau-acc",
        help="robust model: inclination correction time constant without rotation, s.",
    ),
    tau_mag: float = typer.Option(
        9.0, "--tau-mag", help="robust model: heading correction time constant, s."
    ),
    demo: Path | None = typer.Option(
        None, "--demo", help="Write 60 s of simulated IMU data to this CSV first and use it."
    ),
) -> None:
    """Estimate the attitude from gyro, accelerometer and (optional) magnetometer samples."""
    import numpy as np

    from intelligent_lead.cli.validate import check_columns_unique, describe_missing_input
    from intelligent_lead.errors import IntelligentLeadError, InvalidInputError
    from intelligent_lead.estimation.ahrs import AHRSConfig
    from intelligent_lead.estimation.ahrs_robust import RobustAHRSConfig
    from intelligent_lead.estimation.ahrs_sim import simulate_imu_csv
    from intelligent_lead.messages import Frame

    if output is None:
        raise _fail("an output file is required (-o OUT.csv)")
    if frame.lower() not in ("ned", "enu"):
        raise _fail(f"--frame must be ned or enu, got {frame!r}")
    if model not in _MODELS:
        raise _fail(f"--model must be robust or thesis, got {model!r}")
    if gyro_unit not in _GYRO_UNITS:
        raise _fail(f"--gyro-unit must be rad/s or deg/s, got {gyro_unit!r}")
    if acc_unit not in _ACC_UNITS:
        raise _fail(f"--acc-unit must be m/s2 or g, got {acc_unit!r}")
    if demo is not None and input_csv is not None:
        raise _fail(
            f"give an input CSV or --demo, not both (--demo writes {demo}, it would replace "
            "the input when they are one file)"
        )
    nav = Frame(frame.lower())
    try:
        if demo is not None:
            simulate_imu_csv(demo, 60.0, np.random.default_rng(0))
            input_csv = demo
        thesis_config = AHRSConfig(
            frame=nav,
            gyro_noise=gyro_noise,
            accel_noise=accel_noise,
            mag_noise=mag_noise,
            estimate_bias=estimate_bias,
            align_samples=align_samples,
        )
        robust_config = RobustAHRSConfig(
            frame=nav, tau_acc=tau_acc, tau_mag=tau_mag, estimate_bias=estimate_bias
        )
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from None
    if input_csv is None:
        raise _fail("give an input CSV (or --demo IMU.csv)")
    if not input_csv.is_file():
        raise _fail(describe_missing_input(input_csv))
    from intelligent_lead.input_files import check_sample_interval, iter_csv_rows

    rows = iter_csv_rows(input_csv, "IMU CSV")
    first = next(rows, None)
    if first is None:
        raise _fail(f"{input_csv}: no header row")
    header = [c.strip() for c in first[1]]
    check_columns_unique(input_csv, header)
    missing = [c for c in _REQUIRED if c not in header]
    if missing:
        raise _fail(f"{input_csv}: missing column(s) {', '.join(missing)}")
    has_mag = all(c in header for c in _MAG) and not no_mag
    lines, values = _read_rows(input_csv, rows, len(header))
    if not lines:
        raise _fail(f"{input_csv}: no data rows")
    data = np.frombuffer(values, dtype=np.float64).reshape(len(lines), len(header))
    cols = [header.index(c) for c in _REQUIRED + (_MAG if has_mag else ())]
    used = data[:, cols]
    from intelligent_lead.cli.validate import imu_rows_in_range

    # Ranges are physical (rad/s, m/s²): check the values in SI units.
    with np.errstate(over="ignore", invalid="ignore"):
        si = used * np.array([1.0, *[_GYRO_UNITS[gyro_unit]] * 3, *[_ACC_UNITS[acc_unit]] * 3,
                              *[1.0] * (used.shape[1] - 7)])  # fmt: skip
    valid = imu_rows_in_range(si)
    skipped = int(np.count_nonzero(~valid))
    used = used[valid]
    if used.shape[0] == 0:
        raise _fail(f"{input_csv}: no valid rows (all {valid.size} non-finite or out of range)")
    if np.any(np.diff(used[:, 0]) <= 0):
        bad = int(np.argmax(np.diff(used[:, 0]) <= 0)) + 1
        line = np.frombuffer(lines, dtype=np.int64)[valid][bad]
        raise _fail(
            f"{input_csv}:{line}: time is not strictly increasing (t = {used[bad, 0]:g} "
            f"after t = {used[bad - 1, 0]:g})"
        )
    check_sample_interval(input_csv, used[:, 0].tolist(), error=InvalidInputError)
    if used.shape[0] < align_samples:
        raise _fail(
            f"{input_csv}: {used.shape[0]} valid row(s), fewer than --align-samples "
            f"{align_samples}; the filter would never start"
        )
    if float(np.linalg.norm(np.mean(si[valid][:align_samples, 4:7], axis=0))) < 0.1:
        raise _fail(
            f"{input_csv}: the accelerometer reads about zero over the first {align_samples} "
            "rows; gravity is needed to align roll and pitch"
        )
    used[:, 1:4] *= _GYRO_UNITS[gyro_unit]
    used[:, 4:7] *= _ACC_UNITS[acc_unit]
    mag = used[:, 7:10] if has_mag else None
    try:
        if model == "robust":
            out, summary = _run_robust(used, mag, robust_config)
        else:
            out, summary = _run_thesis(used, mag, thesis_config)
    except IntelligentLeadError as exc:
        raise _fail(f"{input_csv}: {exc}") from None
    from intelligent_lead.atomic import atomic_write

    with atomic_write(output) as fh:
        np.savetxt(
            fh, out, delimiter=",", header=",".join(OUTPUT_COLUMNS), comments="", fmt="%.10g"
        )
    typer.echo(
        f"ahrs ({model}): {out.shape[0]} rows written to {output}; {skipped} row(s) with "
        f"NaN/inf skipped; {summary}",
        err=True,
    )


def _read_rows(path: Path, rows: Iterator[tuple[int, list[str]]], width: int) -> tuple[Any, Any]:
    """The data rows as flat ``array('d')`` values and ``array('q')`` line numbers (8 bytes
    a cell: a list of lists of floats would take several times the memory).

    A cell that is not a number reads as NaN: its row is skipped and counted later.
    """
    from array import array

    lines, values = array("q"), array("d")
    for line, row in rows:
        if len(row) != width:
            raise _fail(f"{path}:{line}: {len(row)} fields, header names {width}")
        try:
            values.extend(map(float, row))
        except ValueError:
            del values[len(lines) * width :]
            values.extend(_number(c) for c in row)
        lines.append(line)
    return lines, values


def _number(cell: str) -> float:
    try:
        return float(cell)
    except ValueError:
        return float("nan")


def _run_robust(used: Any, mag: Any, config: Any) -> tuple[Any, str]:
    import numpy as np

    from intelligent_lead.estimation.ahrs_robust import estimate_attitude
    from intelligent_lead.geometry.rotations import quat_to_euler

    track = estimate_attitude(used[:, 0], used[:, 1:4], used[:, 4:7], mag, config)
    # roll, pitch, yaw of C_n^b (2.1): the output quaternion maps body → navigation frame,
    # the same quaternion the thesis model reports
    out = np.empty((used.shape[0], len(OUTPUT_COLUMNS)))
    out[:, 0] = used[:, 0]
    out[:, 1:5] = track.q
    out[:, 5:8] = quat_to_euler(track.q)
    bias = np.degrees(track.gyro_bias[-1])
    summary = (
        f"rest {100 * np.mean(track.rest):.0f} % of samples, magnetometer "
        + (
            f"disturbed {100 * np.mean(track.mag_disturbed):.0f} %"
            if mag is not None
            else "not used (6-D: heading relative to the start, drifts)"
        )
        + f"; final gyro bias {bias[0]:.3f} {bias[1]:.3f} {bias[2]:.3f} deg/s"
    )
    return out, summary


def _run_thesis(used: Any, mag: Any, config: Any) -> tuple[Any, str]:
    import numpy as np

    from intelligent_lead.estimation.ahrs import QuaternionAHRS

    filt = QuaternionAHRS(config)
    out = np.empty((used.shape[0], len(OUTPUT_COLUMNS)))
    for k, row in enumerate(used):
        est = filt.step(row[0], row[1:4], row[4:7], None if mag is None else mag[k])
        out[k, 0] = row[0]
        out[k, 1:5] = est.q
        out[k, 5:8] = est.euler
    stats = filt.stats
    dropped = ", ".join(f"{n}/{r}: {c}" for (n, r), c in sorted(stats.rejected.items())) or "none"
    return out, f"updates dropped: {dropped}"


def register(app: typer.Typer) -> None:
    """Add the ``ahrs`` command to ``app``."""
    app.command("ahrs")(ahrs)
