"""Lead outputs and the lead pipeline: µs per update and the sustainable rate.

No peer library computes the thesis's O_D/O_S/O_T, so ``compute_outputs`` is reported
alone. The pipeline is compared with its own wrist filter fed the same messages
(``LeadEKF`` alone, no reordering, no skeleton bookkeeping, no outputs): the ratio is the
pipeline's overhead. One data second = 250 encoder readings + 100 IMU samples + 30
skeleton frames + 30 outputs.
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks._harness import Row, check_target, median_time, print_table
from intelligent_lead.estimation.lead_ekf import LeadEKF
from intelligent_lead.kinematics.dh import forward_kinematics
from intelligent_lead.kinematics.encoder import angles_to_counts, counts_to_angles
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.lead.outputs import BodyCovariances, compute_outputs
from intelligent_lead.lead.pipeline import LeadPipeline
from intelligent_lead.messages import (
    EncoderReading,
    ImuSample,
    InputMessage,
    Joint,
    SkeletonFrame,
)

_Q = np.array([0.2, -0.6, 0.1, 0.9, 0.2, 0.4, 0.0, 0.0])


def _stream(seconds: float, rng: np.random.Generator) -> list[InputMessage]:
    """A user holding the lead still, with small joint jitter: 250/100/30 Hz streams."""
    T = forward_kinematics(THESIS_LEAD, _Q)
    wrist = T[:3, 3]
    right = wrist - np.array([0.0, math.hypot(0.3, 0.27), 0.0])
    left = right - np.array([0.4, 0.0, 0.0])
    torso = (left + right) / 2 - np.array([0.0, 0.0, 0.3])
    f_b = T[:3, :3].T @ np.array([0.0, 0.0, 9.80665])
    msgs: list[InputMessage] = []
    for k in range(int(seconds * 250)):
        q = _Q + rng.normal(0.0, 0.002, 8)
        msgs.append(EncoderReading(k / 250, angles_to_counts(q)))
    for k in range(int(seconds * 100)):
        msgs.append(ImuSample(k / 100, rng.normal(0, 0.01, 3), f_b + rng.normal(0, 0.02, 3)))
    for k in range(int(seconds * 30)):
        joints = {
            Joint.LEFT_SHOULDER: left + rng.normal(0, 0.01, 3),
            Joint.RIGHT_SHOULDER: right + rng.normal(0, 0.01, 3),
            Joint.TORSO: torso + rng.normal(0, 0.01, 3),
        }
        msgs.append(SkeletonFrame(k / 30, joints))
    return sorted(msgs, key=lambda m: m.t)


def _run_pipeline(msgs: list[InputMessage], seconds: float) -> None:
    pipe = LeadPipeline()
    out_times = iter(np.arange(1, int(seconds * 30)) / 30)
    next_out = next(out_times)
    for m in msgs:
        while m.t > next_out:
            pipe.output(next_out)
            next_out = next(out_times, math.inf)
        pipe.handle(m)


def _run_ekf(msgs: list[InputMessage]) -> None:
    ekf = LeadEKF()
    for m in msgs:
        if isinstance(m, ImuSample):
            ekf.predict_imu(m)
        elif isinstance(m, EncoderReading):
            ekf.update_joint_angles(m.t, counts_to_angles(m.counts))


def main() -> None:
    """Print the table."""
    wrist = np.array([0.2, -0.4, 1.4])
    sl, sr, torso = (
        np.array([-0.2, -0.8, 1.4]),
        np.array([0.2, -0.8, 1.4]),
        np.array([0, -0.8, 1.1]),
    )
    cov = BodyCovariances.isotropic(0.005, 0.03)
    n = 2000
    t_plain = median_time(lambda: compute_outputs(wrist, sl, sr, torso), repeat=5, number=n)
    t_cov = median_time(
        lambda: compute_outputs(wrist, sl, sr, torso, covariances=cov), repeat=5, number=n
    )
    seconds = 2.0
    rng = np.random.default_rng(0)
    msgs = _stream(seconds, rng)
    # shuffled arrival: each message delayed by U(0, 40 ms), within the 50 ms window
    delay = np.array([m.t for m in msgs]) + rng.uniform(0.0, 0.04, len(msgs))
    jittered = [msgs[k] for k in np.argsort(delay, kind="stable")]
    t_pipe = median_time(lambda: _run_pipeline(msgs, seconds), repeat=3)
    t_jit = median_time(lambda: _run_pipeline(jittered, seconds), repeat=3)
    t_ekf = median_time(lambda: _run_ekf(msgs), repeat=3)
    per_s = t_pipe / seconds
    rows = [
        Row("compute_outputs, no covariances", t_plain * 1e6, None, "µs", note="no peer"),
        Row("compute_outputs, with covariances", t_cov * 1e6, None, "µs", note="no peer"),
        Row(
            "pipeline, one data second (in order)",
            per_s * 1e3,
            t_ekf / seconds * 1e3,
            "ms",
            "LeadEKF alone",
        ),
        Row(
            "pipeline, one data second (jittered ≤ 40 ms)",
            t_jit / seconds * 1e3,
            t_ekf / seconds * 1e3,
            "ms",
            "LeadEKF alone",
        ),
        Row("pipeline, per output cycle (1/30 s of data)", per_s / 30 * 1e6, None, "µs"),
        Row("sustainable rate, compute_outputs alone", 1.0 / t_plain, None, "Hz"),
        Row(
            "sustainable output rate, pipeline (in order)",
            30.0 / per_s,
            None,
            "Hz",
            note="inputs at native rates; need 30",
        ),
        Row(
            "sustainable real-time factor (in order)", 1.0 / per_s, None, "×", note="> 1: keeps up"
        ),
        Row("sustainable real-time factor (jittered)", seconds / t_jit, None, "×"),
    ]
    print_table(f"lead outputs and pipeline ({len(msgs)} messages per run)", rows)
    check_target(
        "lead pipeline keeps up with its inputs (real-time factor > 1)",
        f"{1.0 / per_s:.1f}× in order, {seconds / t_jit:.1f}× jittered",
        min(1.0 / per_s, seconds / t_jit) > 1.0,
        measure="sustainable real-time factor (in order)",
    )
