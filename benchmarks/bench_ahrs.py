"""AHRS: intelligent_lead's robust AHRS (and the thesis EKF) vs VQF, ahrs, imufusion.

Two parts. (1) Synthetic (below). (2) Real recordings: the four BROAD development trials
from ``../shared/data/broad-dev/`` (skipped, with the reason, when absent), scored with
the benchmark's metric (total RMS over the ``movement`` samples, ``benchmarks.broad``),
ours with its defaults against VQF 2.1 with its defaults (run here) and the
ahrs.Madgwick figures of ``../shared/data/README.md``. Speed of the batch path that
``ilead ahrs`` uses (µs per sample, CPU time over a whole trial) against imufusion's C
implementation called per sample from Python (its per-call cost includes the binding's
overhead, so the pure C update is cheaper than the figure shown).

Run: ``.venv/bin/python -m benchmarks ahrs``. Data: 200 s at 100 Hz of slow
rotation about all axes (``estimation.ahrs_sim``, NED), gyro white noise 0.01 rad/s,
accelerometer 0.05 m/s², normalised magnetometer 0.01, constant gyro bias
(0.01, −0.01, 0.01) rad/s. Accuracy: RMS attitude error (deg, angle of the rotation
between estimate and truth) after the first 5 s; speed: CPU µs per filter update
(``time.process_time``, median of 5 repeats over 2,000 samples, the update call only; wall
time on the shared machine swings by ±50 % between runs).

Every peer is fed its own conventions, measured here (a wrong one shows as ≥ 38° error):

- ``ahrs.filters.EKF(frame="NED")`` wants the *gravity direction*: the negated
  accelerometer reading; magnetic reference from the dip angle (60°).
- ``ahrs.filters.Madgwick`` estimates the attitude in NWU: its quaternion is mapped to
  NED by ``diag(1, −1, −1)``.
- ``ahrs.filters.Mahony`` works in ENU: mapped by ``[[0, 1, 0], [1, 0, 0], [0, 0, −1]]``.
- ``imufusion`` 1.3.3 ignores ``convention=`` in the ``AhrsSettings`` constructor, so the
  attribute is set afterwards; it wants deg/s and g.

The peers start from the true attitude (a favour; ours aligns from its first samples) and
each gets the best of a few gains, listed in the table's note. Ours runs with gyro-bias
estimation; none of the ``ahrs`` filters estimates a bias except Mahony's integral term.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from benchmarks import broad
from benchmarks._harness import Row, check_target, have, print_table, version
from intelligent_lead.estimation.ahrs import AHRSConfig, QuaternionAHRS
from intelligent_lead.estimation.ahrs_robust import RobustAHRSConfig, estimate_attitude
from intelligent_lead.estimation.ahrs_sim import ImuSimulation, simulate_imu
from intelligent_lead.geometry.rotations import dcm_to_quat, quat_to_dcm
from intelligent_lead.messages import Frame

SECONDS = 200.0
SKIP = 500
TIMING_SAMPLES = 2000
G = 9.80665
M_NWU = np.diag([1.0, -1.0, -1.0])
M_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def _body_to_nav(q: np.ndarray) -> np.ndarray:
    return np.swapaxes(quat_to_dcm(q), -1, -2)


def _rms_deg(q: np.ndarray, sim: ImuSimulation, M: np.ndarray) -> float:
    """RMS angle (deg) between the estimate mapped to NED by ``M`` and the truth."""
    R = M @ _body_to_nav(q)
    Rt = _body_to_nav(sim.q_true)
    c = (np.einsum("kij,kij->k", R, Rt) - 1.0) / 2.0
    ang = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
    return float(np.sqrt(np.mean(ang[SKIP:] ** 2)))


def _per_update_us(step: Callable[[int], object], n: int) -> float:
    samples = []
    for _ in range(5):
        start = time.process_time()
        for i in range(1, n):
            step(i)
        samples.append((time.process_time() - start) / (n - 1) * 1e6)
    return float(np.median(samples))


def _ours(sim: ImuSimulation) -> tuple[float, float]:
    cfg = AHRSConfig(estimate_bias=True)
    f = QuaternionAHRS(cfg)
    q = np.empty((sim.t.size, 4))
    for i in range(sim.t.size):
        f.update(sim.t[i], sim.gyro[i], sim.accel[i], sim.mag[i])
        q[i] = f.estimate().q
    err = _rms_deg(q, sim, np.eye(3))
    g = QuaternionAHRS(cfg)
    offset = [0.0]

    def step(i: int) -> None:
        g.update(sim.t[i] + offset[0], sim.gyro[i], sim.accel[i], sim.mag[i])

    n = TIMING_SAMPLES
    times = []
    for rep in range(5):
        offset[0] = rep * 1000.0
        start = time.process_time()
        for i in range(n):
            step(i)
        times.append((time.process_time() - start) / n * 1e6)
    return err, float(np.median(times))


def _robust(sim: ImuSimulation) -> tuple[float, float]:
    """The default filter through its batch path: error, and CPU µs per sample."""
    cfg = RobustAHRSConfig()
    estimate_attitude(sim.t[:10], sim.gyro[:10], sim.accel[:10], sim.mag[:10], cfg)  # compile
    track = estimate_attitude(sim.t, sim.gyro, sim.accel, sim.mag, cfg)
    err = _rms_deg(track.q, sim, np.eye(3))
    times = []
    for _ in range(5):
        start = time.process_time()
        estimate_attitude(sim.t, sim.gyro, sim.accel, sim.mag, cfg)
        times.append((time.process_time() - start) / sim.t.size * 1e6)
    return err, float(np.median(times))


def _vqf(sim: ImuSimulation) -> tuple[float, float, str]:
    from vqf import VQF

    dt = float(sim.t[1] - sim.t[0])
    gyr, acc, mag = (np.ascontiguousarray(x) for x in (sim.gyro, sim.accel, sim.mag))
    out = VQF(dt).updateBatch(gyr, acc, mag)
    err = _rms_deg(out["quat9D"], sim, M_ENU)  # VQF's earth frame is ENU
    times = []
    for _ in range(5):
        start = time.process_time()
        VQF(dt).updateBatch(gyr, acc, mag)
        times.append((time.process_time() - start) / sim.t.size * 1e6)
    return err, float(np.median(times)), "defaults, updateBatch"


def _q0(sim: ImuSimulation, M: np.ndarray) -> np.ndarray:
    return np.asarray(dcm_to_quat((M @ _body_to_nav(sim.q_true[0])).T))


def _ahrs_ekf(sim: ImuSimulation) -> tuple[float, float, str]:
    from ahrs.filters import EKF

    n = sim.t.size
    best = (math.inf, "")
    for scale in (1.0, 3.0):
        noises = [
            (scale * 0.01) ** 2,
            (scale * 0.05 / G) ** 2,
            (scale * 0.01) ** 2,
        ]
        f = EKF(
            gyr=sim.gyro[:2], acc=-sim.accel[:2], mag=sim.mag[:2], frequency=100.0,
            frame="NED", magnetic_ref=60.0, noises=noises,
        )  # fmt: skip
        q = np.empty((n, 4))
        q[0] = _q0(sim, np.eye(3))
        for i in range(1, n):
            q[i] = f.update(q[i - 1], sim.gyro[i], -sim.accel[i], sim.mag[i])
        err = _rms_deg(q, sim, np.eye(3))
        if err < best[0]:
            best = (err, f"noise x{scale:g}")
    qq = [q[0]]

    def step(i: int) -> None:
        qq[0] = f.update(qq[0], sim.gyro[i], -sim.accel[i], sim.mag[i])

    return best[0], _per_update_us(step, TIMING_SAMPLES), best[1]


def _ahrs_madgwick(sim: ImuSimulation) -> tuple[float, float, str]:
    from ahrs.filters import Madgwick

    n = sim.t.size
    best = (math.inf, "")
    for gain in (0.033, 0.1, 0.3):
        f = Madgwick(frequency=100.0, gain=gain)
        q = np.empty((n, 4))
        q[0] = _q0(sim, M_NWU)
        for i in range(1, n):
            q[i] = f.updateMARG(q[i - 1], sim.gyro[i], sim.accel[i], sim.mag[i])
        err = _rms_deg(q, sim, M_NWU)
        if err < best[0]:
            best = (err, f"gain {gain:g}")
    qq = [q[0]]

    def step(i: int) -> None:
        qq[0] = f.updateMARG(qq[0], sim.gyro[i], sim.accel[i], sim.mag[i])

    return best[0], _per_update_us(step, TIMING_SAMPLES), best[1]


def _ahrs_mahony(sim: ImuSimulation) -> tuple[float, float, str]:
    from ahrs.filters import Mahony

    n = sim.t.size
    best = (math.inf, "")
    for kp, ki in ((1.0, 0.3), (0.3, 0.05)):
        f = Mahony(frequency=100.0, k_P=kp, k_I=ki)
        q = np.empty((n, 4))
        q[0] = _q0(sim, M_ENU)
        for i in range(1, n):
            q[i] = f.updateMARG(q[i - 1], sim.gyro[i], sim.accel[i], sim.mag[i])
        err = _rms_deg(q, sim, M_ENU)
        if err < best[0]:
            best = (err, f"k_P {kp:g} k_I {ki:g}")
    qq = [q[0]]

    def step(i: int) -> None:
        qq[0] = f.updateMARG(qq[0], sim.gyro[i], sim.accel[i], sim.mag[i])

    return best[0], _per_update_us(step, TIMING_SAMPLES), best[1]


def _imufusion(sim: ImuSimulation) -> tuple[float, float, str]:
    import imufusion

    n = sim.t.size
    gyr = np.degrees(sim.gyro)
    acc = sim.accel / G
    best = (math.inf, "")
    for gain in (0.5, 0.1):
        a = imufusion.Ahrs()
        settings = imufusion.AhrsSettings()
        settings.convention = imufusion.CONVENTION_NED  # the constructor argument is ignored
        settings.sample_rate = 100.0
        settings.gain = gain
        a.set_settings(settings)
        a.set_quaternion(_q0(sim, np.eye(3)))
        q = np.empty((n, 4))
        q[0] = _q0(sim, np.eye(3))
        for i in range(1, n):
            a.update(gyr[i], acc[i], sim.mag[i])
            q[i] = np.asarray(a.get_quaternion())
        err = _rms_deg(q, sim, np.eye(3))
        if err < best[0]:
            best = (err, f"gain {gain:g}")

    def step(i: int) -> None:
        a.update(gyr[i], acc[i], sim.mag[i])

    return best[0], _per_update_us(step, TIMING_SAMPLES), best[1]


def _imufusion_us(gyr: np.ndarray, acc: np.ndarray, mag: np.ndarray, rate: float) -> float:
    """imufusion's CPU µs per update (one Python call per sample), median of 3."""
    import imufusion

    g, a = np.degrees(gyr), acc / G
    times = []
    for _ in range(3):
        f = imufusion.Ahrs()
        start = time.process_time()
        for i in range(g.shape[0]):
            f.update(g[i], a[i], mag[i])
        times.append((time.process_time() - start) / g.shape[0] * 1e6)
    del rate
    return float(np.median(times))


def _real_data() -> None:
    """Rows per BROAD development trial: ours (defaults) vs VQF and Madgwick's figure."""
    if not broad.available():
        reason = f"BROAD development trials not found in {broad.DATA_DIR}"
        print(f"AHRS real-data rows skipped: {reason}")
        check_target("BROAD: every dev trial ≤ ahrs.Madgwick's figure", reason, None)
        check_target("BROAD: mean over the dev trials ≤ VQF's (2.40°)", reason, None)
        return
    rows: list[Row] = []
    totals: list[float] = []
    misses: list[str] = []
    speed: tuple[float, float] | None = None
    cfg = RobustAHRSConfig(frame=Frame.ENU)
    for i, name in enumerate(broad.TRIALS):
        trial = broad.load(broad.DATA_DIR / f"{name}.mat")
        start = time.process_time()
        track = estimate_attitude(trial.t, trial.gyro, trial.accel, trial.mag, cfg)
        us = (time.process_time() - start) / trial.t.size * 1e6
        total = broad.score(track.q, trial).total
        totals.append(total)
        madgwick = broad.PEERS["madgwick"][i]
        if total > madgwick:
            misses.append(f"{name[:2]} {total:.2f} > {madgwick:.2f}")
        if have("vqf"):
            from vqf import VQF

            gyr, acc, mag = (np.ascontiguousarray(x) for x in (trial.gyro, trial.accel, trial.mag))
            out = VQF(float(trial.t[1] - trial.t[0])).updateBatch(gyr, acc, mag)
            v = broad.score(out["quat9D"], trial).total
            rows.append(Row(f"BROAD {name} total RMS", total, v, "deg", "VQF", "defaults"))
        else:
            rows.append(Row(f"BROAD {name} total RMS", total, None, "deg", "VQF"))
        rows.append(Row(f"BROAD {name} total RMS", total, madgwick, "deg", "ahrs Madgwick",
                        "README figure"))  # fmt: skip
        if i == 0 and have("imufusion"):
            rate = 1.0 / float(trial.t[1] - trial.t[0])
            speed = (us, _imufusion_us(trial.gyro, trial.accel, trial.mag, rate))
    mean = float(np.mean(totals))
    rows.append(Row("BROAD mean total RMS", mean, float(np.mean(broad.PEERS["vqf"])), "deg",
                    "VQF (README)"))  # fmt: skip
    if speed is not None:
        rows.append(Row("µs per sample, batch path (trial 02)", speed[0], speed[1], "µs",
                        f"imufusion {version('imufusion')}", "per Python call"))  # fmt: skip
    print_table("AHRS on real recordings (BROAD dev trials), robust defaults, ENU", rows)
    check_target(
        "BROAD: every dev trial ≤ ahrs.Madgwick's figure",
        "all at or below" if not misses else "missed: " + "; ".join(misses),
        not misses,
    )
    check_target(
        "BROAD: mean over the dev trials ≤ VQF's (2.40°)", f"ours {mean:.2f}°", mean <= 2.40
    )
    if speed is None:
        check_target("AHRS batch path within 3× of imufusion per update", "imufusion missing", None)
    else:
        check_target(
            "AHRS batch path within 3× of imufusion per update",
            f"ours {speed[0]:.3g} µs, imufusion {speed[1]:.3g} µs per update",
            speed[0] <= 3.0 * speed[1],
            measure="µs per sample, batch path (trial 02)",
        )


def main() -> None:
    """Print the synthetic and real-data tables and check the targets."""
    sim = simulate_imu(SECONDS, np.random.default_rng(0))
    err_ours, us_ours = _ours(sim)
    err_rob, us_rob = _robust(sim)
    rows: list[Row] = []
    peers: list[tuple[str, str, Callable[[ImuSimulation], tuple[float, float, str]]]] = [
        ("vqf", "VQF", _vqf),
        ("ahrs", "ahrs EKF", _ahrs_ekf),
        ("ahrs", "ahrs Madgwick", _ahrs_madgwick),
        ("ahrs", "ahrs Mahony", _ahrs_mahony),
        ("imufusion", "imufusion", _imufusion),
    ]
    errors: dict[str, float] = {}
    times: dict[str, float] = {}
    for module, name, fn in peers:
        if not have(module):
            rows.append(Row(f"thesis EKF RMS error vs {name}", err_ours, None, "deg", name))
            rows.append(Row(f"robust RMS error vs {name}", err_rob, None, "deg", name))
            rows.append(Row(f"robust µs per update vs {name}", us_rob, None, "µs", name))
            continue
        err, us, note = fn(sim)
        errors[name], times[name] = err, us
        label = f"{name} {version(module)}".strip()
        rows.append(Row(f"thesis EKF RMS error vs {name}", err_ours, err, "deg", label, note))
        rows.append(Row(f"robust RMS error vs {name}", err_rob, err, "deg", label, note))
        rows.append(Row(f"robust µs per update vs {name}", us_rob, us, "µs", label))
    rows.append(Row("thesis EKF µs per update (streaming)", us_ours, None, "µs"))
    print_table("AHRS: synthetic, 200 s at 100 Hz, constant 0.57 °/s gyro bias", rows)
    print("(peer/ours > 1: ours is more accurate (errors) or faster (times))")
    if errors:
        best = min(errors, key=errors.__getitem__)
        measured = f"thesis EKF {err_ours:.3g}°, best peer {best} {errors[best]:.3g}°"
        if len(errors) < len(peers):
            measured += " (some peers missing)"
        check_target("AHRS (thesis EKF) synthetic error ≤ best peer's", measured,
                     err_ours <= errors[best])  # fmt: skip
    else:
        check_target("AHRS (thesis EKF) synthetic error ≤ best peer's", "all peers missing", None)
    ekf = times.get("ahrs EKF")
    check_target(
        "AHRS µs per update ≤ ½ of ahrs.EKF's",
        "ahrs missing" if ekf is None else f"robust {us_rob:.3g} µs, ahrs.EKF {ekf:.3g} µs",
        None if ekf is None else us_rob <= 0.5 * ekf,
    )
    _real_data()
