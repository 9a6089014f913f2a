"""``ilead gps-ins IMU.csv GPS.csv -o OUT.csv``: loosely coupled GPS/INS over logged data.

IMU CSV (header row, comma separated): ``t, gyr_x, gyr_y, gyr_z`` (rad/s, body FRD),
``acc_x, acc_y, acc_z`` (specific force, m/s²), optional ``mag_x, mag_y, mag_z``.
GPS CSV: ``t, lat, lon, height`` (degrees, degrees, metres above the WGS-84 ellipsoid),
optional ``v_n, v_e, v_d`` (m/s) and ``dop``. Output: ``t, lat, lon, height`` (degrees,
metres), ``v_n, v_e, v_d`` (m/s), ``roll, pitch, yaw`` (rad) and ``std_n, std_e, std_d``
(m). Bad input (missing columns, unparsable or non-finite values, time going backwards)
exits with code 2 and names the file and line.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import typer

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from intelligent_lead.estimation.gps_ins_run import GpsInsTrack
    from intelligent_lead.messages import GpsFix

__all__ = ["read_gps_csv", "read_imu_csv", "register"]

IMU_COLUMNS = ("t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z")
MAG_COLUMNS = ("mag_x", "mag_y", "mag_z")
GPS_COLUMNS = ("t", "lat", "lon", "height")
GPS_VELOCITY = ("v_n", "v_e", "v_d")
MAX_HEIGHT_M = 1.0e5
"""Largest |height| of a GPS fix, m (100 km: above it a fix is not from a ground receiver)."""
MAX_IMU_GAP_S = 60.0
"""Largest step between IMU rows, s; a later row is a bad row (a clock jump, not a
dropout the strapdown integration could bridge). The lead CSV's limit is the same."""
MAX_REPORTED_ROWS = 10
"""Bad rows named one by one on stderr; the rest are only counted."""
OUTPUT_COLUMNS = (
    "t",
    "lat",
    "lon",
    "height",
    "v_n",
    "v_e",
    "v_d",
    "roll",
    "pitch",
    "yaw",
    "std_n",
    "std_e",
    "std_d",
)


def _read_table(
    path: Path,
    required: tuple[str, ...],
    optional: tuple[str, ...],
    bad: list[str],
    max_gap: float = math.inf,
) -> tuple[list[str], list[tuple[int, list[float]]]]:
    """Rows of the wanted columns as floats, with their 1-based line numbers.

    A row that cannot be used (wrong field count, not a number, not finite, a time that
    does not increase) is skipped and described in ``bad`` as ``path:line: why``; a file
    with no usable row is an error naming its first bad row.
    """
    from intelligent_lead.cli.validate import check_columns_unique
    from intelligent_lead.errors import InvalidInputError, LogFormatError
    from intelligent_lead.input_files import iter_csv_rows

    header: list[str] | None = None
    rows: list[tuple[int, list[float]]] = []
    index: dict[str, int] = {}
    columns: list[str] = []
    last_t = -math.inf
    for line_no, row in iter_csv_rows(path, "CSV file", LogFormatError):
        if header is None:
            header = [c.strip() for c in row]
            check_columns_unique(path, header)
            missing = [c for c in required if c not in header]
            if missing:
                raise LogFormatError(
                    f"{path}: missing column(s) {', '.join(missing)} (header: {', '.join(header)})"
                )
            columns = list(required) + [c for c in optional if c in header]
            index = {c: header.index(c) for c in columns}
            continue
        problem = _row_problem(row, header, columns, index, last_t, max_gap)
        if problem:
            bad.append(f"{path}:{line_no}: {problem}")
            continue
        values = [float(row[index[c]]) for c in columns]
        last_t = values[0]
        rows.append((line_no, values))
    if header is None or (not rows and not bad):
        raise LogFormatError(f"{path}: no header or no data rows")
    if not rows:
        raise InvalidInputError(f"{bad[0]} (every one of the {len(bad)} data row(s) is bad)")
    return columns, rows


def _row_problem(
    row: list[str],
    header: list[str],
    columns: list[str],
    index: dict[str, int],
    last_t: float,
    max_gap: float,
) -> str:
    """Why a data row cannot be used ("" when it can)."""
    if len(row) != len(header):
        return f"expected {len(header)} fields, got {len(row)}"
    for c in columns:
        cell = row[index[c]].strip()
        try:
            v = float(cell)
        except ValueError:
            return f"{c} = {cell[:40]!r} is not a number"
        if not math.isfinite(v):
            return f"{c} = {cell[:40]!r} is not finite"
    t = float(row[index[columns[0]]])
    if t <= last_t:
        return f"t = {t} does not increase"
    if math.isfinite(last_t) and t - last_t > max_gap:
        return f"t = {t} jumps {t - last_t:g} s after the previous row (at most {max_gap:g} s)"
    return ""


def read_imu_csv(
    path: Path, bad: list[str] | None = None
) -> tuple[
    NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None
]:
    """Read an IMU CSV: ``(t (N,), gyro (N, 3), accel (N, 3), mag (N, 3) or None)``.

    Unusable rows are skipped and described in ``bad`` (when given).
    """
    import numpy as np

    from intelligent_lead.cli.validate import imu_rows_in_range
    from intelligent_lead.errors import InvalidInputError
    from intelligent_lead.input_files import check_sample_interval

    skipped = bad if bad is not None else []
    already = len(skipped)
    columns, rows = _read_table(path, IMU_COLUMNS, MAG_COLUMNS, skipped, MAX_IMU_GAP_S)
    total = len(rows) + len(skipped) - already
    data = np.array([r for _, r in rows], dtype=np.float64)
    usable = imu_rows_in_range(data)
    out_of_range = [
        f"{path}:{rows[k][0]}: gyro, specific force or magnetometer out of physical range"
        for k in np.flatnonzero(~usable)
    ]
    skipped += out_of_range
    if not np.any(usable):
        raise InvalidInputError(f"{skipped[already]} (every one of the {total} IMU row(s) is bad)")
    data = data[usable]
    check_sample_interval(path, data[:, 0].tolist())
    mag = data[:, 7:10] if all(c in columns for c in MAG_COLUMNS) else None
    return data[:, 0], data[:, 1:4], data[:, 4:7], mag


def read_gps_csv(path: Path, bad: list[str] | None = None) -> list[GpsFix]:
    """Read a GPS CSV into :class:`~intelligent_lead.messages.GpsFix` values (rad inside).

    Unusable rows (unreadable, or a latitude/longitude out of range) are skipped and
    described in ``bad`` (when given); a file without one usable fix is an error.
    """
    import numpy as np

    from intelligent_lead.errors import InvalidInputError
    from intelligent_lead.messages import GpsFix

    skipped = bad if bad is not None else []
    columns, rows = _read_table(path, GPS_COLUMNS, (*GPS_VELOCITY, "dop"), skipped)
    has_v = all(c in columns for c in GPS_VELOCITY)
    fixes: list[GpsFix] = []
    for line_no, r in rows:
        rec = dict(zip(columns, r, strict=True))
        if not (-90.0 < rec["lat"] < 90.0 and -180.0 <= rec["lon"] <= 360.0):
            skipped.append(f"{path}:{line_no}: lat/lon out of range ({rec['lat']}, {rec['lon']})")
            continue
        if abs(rec["height"]) > MAX_HEIGHT_M:
            skipped.append(
                f"{path}:{line_no}: height {rec['height']:g} m is beyond ±{MAX_HEIGHT_M:g} m"
            )
            continue
        try:
            fixes.append(
                GpsFix(
                    t=rec["t"],
                    latitude=math.radians(rec["lat"]),
                    longitude=math.radians(rec["lon"]),
                    height=rec["height"],
                    velocity_ned=np.array([rec[c] for c in GPS_VELOCITY]) if has_v else None,
                    dop=rec.get("dop"),
                )
            )
        except InvalidInputError as exc:
            skipped.append(f"{path}:{line_no}: {exc}")
    if not fixes:
        raise InvalidInputError(f"{skipped[0]} (every one of the {len(skipped)} GPS row(s) is bad)")
    return fixes


def register(app: typer.Typer) -> None:
    """Add the ``gps-ins`` command to ``app``."""

    @app.command("gps-ins")
    def gps_ins(
        imu_csv: Path = typer.Argument(..., help="IMU CSV (t, gyr_*, acc_*, optional mag_*)."),
        gps_csv: Path = typer.Argument(..., help="GPS CSV (t, lat, lon, height [, v_*, dop])."),
        output: Path = typer.Option(..., "-o", "--output", help="Output CSV."),
        align_seconds: float = typer.Option(
            1.0, help="Static levelling interval at the start of the IMU log, s."
        ),
        yaw_deg: float | None = typer.Option(
            None, "--yaw", help="Initial heading, degrees from north (default: magnetometer or 0)."
        ),
        yaw_std_deg: float = typer.Option(10.0, "--yaw-std", help="Initial heading std, deg."),
        declination_deg: float = typer.Option(0.0, "--declination", help="Magnetic decl., deg."),
        max_dop: float = typer.Option(6.0, help="Skip fixes with a DOP above this."),
        position_std: float = typer.Option(1.5, help="GPS horizontal position std, m."),
        height_std: float = typer.Option(3.0, help="GPS height std, m."),
        velocity_std: float = typer.Option(0.1, help="GPS velocity std, m/s."),
        decimate: int = typer.Option(1, help="Write every N-th IMU-rate row."),
    ) -> None:
        """Fuse an IMU log and a GPS log with the error-state EKF of thesis §3.2."""
        from intelligent_lead.errors import IntelligentLeadError, InvalidInputError
        from intelligent_lead.estimation.gps_ins import GpsInsConfig
        from intelligent_lead.estimation.gps_ins_run import AlignmentConfig, run_gps_ins

        bad: list[str] = []
        try:
            t, gyro, accel, mag = read_imu_csv(imu_csv, bad)
            fixes = read_gps_csv(gps_csv, bad)
            if t.size < 2:
                raise InvalidInputError(
                    f"{imu_csv}: {t.size} usable IMU row(s); at least 2 are needed"
                    + (f" (first bad row: {bad[0]})" if bad else "")
                )
            if not any(t[0] <= fix.t <= t[-1] for fix in fixes):
                raise InvalidInputError(
                    f"{gps_csv}: no fix lies in the IMU log's time span [{t[0]:g}, {t[-1]:g}] s "
                    f"of {imu_csv} (fixes from {fixes[0].t:g} to {fixes[-1].t:g} s): "
                    "do the two files share one clock?"
                )
            config = GpsInsConfig(
                position_std=(position_std, position_std, height_std),
                velocity_std=velocity_std,
                max_dop=max_dop,
            )
            alignment = AlignmentConfig(
                duration=align_seconds,
                yaw=None if yaw_deg is None else math.radians(yaw_deg),
                yaw_std=math.radians(yaw_std_deg),
                declination=math.radians(declination_deg),
            )
            track = run_gps_ins(
                t, gyro, accel, fixes, config, alignment, mag=mag, decimate=decimate
            )
        except IntelligentLeadError as exc:
            from intelligent_lead.cli.guard import one_line

            typer.echo(f"error: {one_line(exc)}", err=True)
            raise typer.Exit(2) from None
        _write_track(output, track)
        for message in bad[:MAX_REPORTED_ROWS]:
            typer.echo(f"bad row: {message}", err=True)
        stats = track.stats
        typer.echo(
            f"wrote {track.t.size} rows to {output}; GPS accepted {sum(stats.accepted.values())}, "
            f"rejected/skipped {stats.total_rejected}; {len(bad)} bad row(s) skipped"
        )


def _write_track(path: Path, track: GpsInsTrack) -> None:
    import numpy as np

    data = np.column_stack(
        [
            track.t,
            np.degrees(track.llh[:, 0]),
            np.degrees(track.llh[:, 1]),
            track.llh[:, 2],
            track.velocity,
            track.euler,
            track.position_std,
        ]
    )
    fmt = ["%.6f", "%.9f", "%.9f"] + ["%.4f"] * 4 + ["%.6f"] * 3 + ["%.4f"] * 3
    from intelligent_lead.atomic import atomic_write

    with atomic_write(path) as fh:
        np.savetxt(fh, data, delimiter=",", header=",".join(OUTPUT_COLUMNS), comments="", fmt=fmt)
