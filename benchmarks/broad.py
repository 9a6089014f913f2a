"""BROAD real-IMU trials: convert to the ``ilead ahrs`` CSV, run, and score.

BROAD (Laidig, Caruso, Cereatti, Seel, *Data* 6(7), 2021, CC BY 4.0) holds real IMU
recordings with optical ground truth; four development trials are in
``../shared/data/broad-dev/`` (see ``../shared/data/README.md``).

Metric (the benchmark's): with ``q_est`` and ``q_opt`` both mapping sensor vectors into
the earth frame, ``e = q_est ⊗ q_opt⁻¹``; total = ``2 acos|e_w|``, heading =
``2 atan|e_z / e_w|``, inclination = ``2 acos √(e_w² + e_z²)``; RMS over the ``movement``
samples, NaN ignored.

Use::

    python -m benchmarks.broad convert TRIAL.mat IMU.csv     # ilead ahrs input
    python -m benchmarks.broad score TRIAL.mat OUT.csv       # score an ilead ahrs output
    python -m benchmarks.broad table [--model robust|thesis] # all dev trials, via the CLI
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

DATA_DIR = Path(__file__).resolve().parent.parent.parent / "shared" / "data" / "broad-dev"
"""``../shared/data/broad-dev`` relative to the repository root."""

TRIALS = (
    "02_undisturbed_slow_rotation_B",
    "08_undisturbed_fast_rotation_with_breaks_A",
    "15_undisturbed_fast_translation_A",
    "30_disturbed_stationary_magnet_C",
)

PEERS = {
    # total RMS, deg, from ../shared/data/README.md (the issue's table)
    "vqf": (1.38, 3.34, 2.31, 2.57),
    "madgwick": (1.67, 3.07, 8.69, 7.13),
}


@dataclass(frozen=True, slots=True, eq=False)
class Trial:
    """One BROAD trial: IMU (rad/s, m/s², µT), optical truth, scored samples."""

    name: str
    t: FloatArray
    gyro: FloatArray
    accel: FloatArray
    mag: FloatArray
    q_opt: FloatArray
    movement: NDArray[np.bool_]


@dataclass(frozen=True, slots=True)
class Score:
    """RMS errors over the movement samples, deg."""

    total: float
    heading: float
    inclination: float


def available() -> bool:
    """True when the development trials are present."""
    return all((DATA_DIR / f"{name}.mat").is_file() for name in TRIALS)


def load(path: Path) -> Trial:
    """Read one BROAD ``.mat`` trial."""
    from scipy.io import loadmat

    d = loadmat(str(path), squeeze_me=True)
    rate = float(d["sampling_rate"])
    n = d["imu_gyr"].shape[0]
    return Trial(
        name=path.stem,
        t=np.arange(n) / rate,
        gyro=np.asarray(d["imu_gyr"], dtype=np.float64),
        accel=np.asarray(d["imu_acc"], dtype=np.float64),
        mag=np.asarray(d["imu_mag"], dtype=np.float64),
        q_opt=np.asarray(d["opt_quat"], dtype=np.float64),
        movement=np.asarray(d["movement"], dtype=bool),
    )


def write_csv(trial: Trial, path: Path) -> None:
    """Write ``trial`` in the ``ilead ahrs`` input format (rad/s, m/s², µT)."""
    data = np.column_stack((trial.t, trial.gyro, trial.accel, trial.mag))
    header = "t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z,mag_x,mag_y,mag_z"
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.9g")


def _qmul(a: FloatArray, b: FloatArray) -> FloatArray:
    a0, a1, a2, a3 = a.T
    b0, b1, b2, b3 = b.T
    return np.stack(
        (
            a0 * b0 - a1 * b1 - a2 * b2 - a3 * b3,
            a0 * b1 + a1 * b0 + a2 * b3 - a3 * b2,
            a0 * b2 - a1 * b3 + a2 * b0 + a3 * b1,
            a0 * b3 + a1 * b2 - a2 * b1 + a3 * b0,
        ),
        axis=-1,
    )


def score(q_est: FloatArray, trial: Trial) -> Score:
    """The benchmark's errors of ``q_est`` (N, 4; sensor → ENU earth frame)."""
    conj = trial.q_opt * np.array([1.0, -1.0, -1.0, -1.0])
    e = _qmul(q_est, conj)
    ok = trial.movement & np.all(np.isfinite(e), axis=1)
    e = e[ok]
    ew = np.abs(e[:, 0])
    total = 2.0 * np.arccos(np.clip(ew, 0.0, 1.0))
    heading = 2.0 * np.arctan(np.abs(e[:, 3] / np.maximum(ew, 1e-300)))
    incl = 2.0 * np.arccos(np.clip(np.sqrt(e[:, 0] ** 2 + e[:, 3] ** 2), 0.0, 1.0))

    def rms(x: FloatArray) -> float:
        return float(np.degrees(np.sqrt(np.mean(x**2))))

    return Score(rms(total), rms(heading), rms(incl))


def run_cli(trial: Trial, extra: list[str]) -> FloatArray:
    """Run ``ilead ahrs IN.csv -o OUT.csv --frame enu`` (plus ``extra``); the quaternions."""
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "imu.csv"
        out = Path(tmp) / "out.csv"
        write_csv(trial, src)
        cmd = [sys.executable, "-m", "intelligent_lead", "ahrs", str(src), "-o", str(out)]
        subprocess.run([*cmd, "--frame", "enu", *extra], check=True)
        est = np.genfromtxt(out, delimiter=",", names=True)
    return np.column_stack((est["qw"], est["qx"], est["qy"], est["qz"]))


def main(argv: list[str] | None = None) -> None:
    """Command line: ``convert``, ``score`` or ``table`` (see the module docstring)."""
    ap = argparse.ArgumentParser(prog="python -m benchmarks.broad")
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("convert")
    c.add_argument("mat", type=Path)
    c.add_argument("csv", type=Path)
    s = sub.add_parser("score")
    s.add_argument("mat", type=Path)
    s.add_argument("out", type=Path)
    t = sub.add_parser("table")
    t.add_argument("extra", nargs="*", help="further ilead ahrs options (after --)")
    args = ap.parse_args(argv)
    if args.cmd == "convert":
        write_csv(load(args.mat), args.csv)
    elif args.cmd == "score":
        trial = load(args.mat)
        est = np.genfromtxt(args.out, delimiter=",", names=True)
        q = np.column_stack((est["qw"], est["qx"], est["qy"], est["qz"]))
        r = score(q, trial)
        print(f"total {r.total:.2f}  heading {r.heading:.2f}  inclination {r.inclination:.2f} deg")
    else:
        if not available():
            print(f"skipped: BROAD trials not found in {DATA_DIR}")
            return
        print("| trial | total | heading | inclination | VQF | Madgwick |")
        print("|---|---|---|---|---|---|")
        totals = []
        for i, name in enumerate(TRIALS):
            trial = load(DATA_DIR / f"{name}.mat")
            r = score(run_cli(trial, list(args.extra)), trial)
            totals.append(r.total)
            print(
                f"| {name} | {r.total:.2f} | {r.heading:.2f} | {r.inclination:.2f} | "
                f"{PEERS['vqf'][i]:.2f} | {PEERS['madgwick'][i]:.2f} |"
            )
        print(
            f"| mean | {np.mean(totals):.2f} | | | {np.mean(PEERS['vqf']):.2f} | "
            f"{np.mean(PEERS['madgwick']):.2f} |"
        )


if __name__ == "__main__":
    main()
