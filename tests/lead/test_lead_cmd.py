"""``ilead lead`` on the experiment-5.1 script, bad rows, and the sensor form."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from intelligent_lead.cli.main import app
from intelligent_lead.kinematics.dh import forward_kinematics
from intelligent_lead.kinematics.encoder import angles_to_counts
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.lead.gestures import (
    experiment_5_1_schedule,
    experiment_5_1_trajectory,
    write_gesture_csv,
)
from intelligent_lead.lead.offline import OUTPUT_COLUMNS
from intelligent_lead.lead.outputs import Handedness


def _run(*args: str):
    return CliRunner().invoke(app, ["lead", *args])


def _read(path):
    with path.open() as fh:
        rows = list(csv.DictReader(fh))
    return rows


def _at(rows, t):
    return min(rows, key=lambda r: abs(float(r["t"]) - t))


@pytest.mark.parametrize("hand", list(Handedness))
def test_experiment_5_1_script(tmp_path, hand):
    src, out = tmp_path / "g.csv", tmp_path / "o.csv"
    write_gesture_csv(src, experiment_5_1_trajectory(handedness=hand))
    args = [str(src), "-o", str(out)] + (["--left-handed"] if hand is Handedness.LEFT else [])
    res = _run(*args)
    assert res.exit_code == 0, res.output
    rows = _read(out)
    assert tuple(rows[0].keys()) == OUTPUT_COLUMNS
    window = {p.name: (p.start, p.end) for p in experiment_5_1_schedule()}
    end = max(e for _, e in window.values()) + window["speed_up"][0]
    assert len(rows) == round(end * 30.0) + 1  # 30 Hz, both ends included
    mid = {name: 0.5 * (a + b) for name, (a, b) in window.items()}
    # the four gestures at their peaks: faster, slower, left, right
    assert float(_at(rows, mid["speed_up"])["speed_command"]) > 0.05
    assert float(_at(rows, mid["slow_down"])["speed_command"]) < -0.05
    assert float(_at(rows, mid["left"])["turn_command"]) > 0.1
    assert float(_at(rows, mid["right"])["turn_command"]) < -0.1
    # gated ⇔ commands exactly 0; distance output throughout
    for r in rows:
        assert math.isfinite(float(r["user_distance"]))
        assert float(r["user_distance"]) > 0
        if r["gate"] == "0":
            assert float(r["speed_command"]) == 0.0
            assert float(r["turn_command"]) == 0.0
    gates = [r["gate"] for r in rows]
    reasons = [r["reason"] for r in rows]
    # θ_V crosses 45° both ways while bending, the wrist crosses torso height both ways
    (b0, b1), (l0, l1) = window["bend"], window["lower_wrist"]
    bend = [r for r in rows if b0 <= float(r["t"]) <= b1]
    low = [r for r in rows if l0 <= float(r["t"]) <= l1]
    for seg, reason in ((bend, "bent_over"), (low, "arm_low")):
        g = "".join(r["gate"] for r in seg)
        assert "10" in g
        assert "01" in g
        assert reason in {r["reason"] for r in seg}
    assert gates[0] == gates[-1] == "1"
    assert set(reasons) == {"open", "bent_over", "arm_low"}
    thv = [float(r["theta_v"]) for r in bend]
    assert min(thv) < math.pi / 4 < max(thv)


def test_bad_rows_are_reported_with_line_numbers(tmp_path):
    src, out = tmp_path / "g.csv", tmp_path / "o.csv"
    write_gesture_csv(src, experiment_5_1_trajectory(rate_hz=2.0))
    lines = src.read_text().splitlines()
    cells = lines[3].split(",")
    cells[5] = "abc"  # line 4: not a number
    lines[3] = ",".join(cells)
    cells = lines[5].split(",")
    cells[14] = ""  # line 6: wrist_y missing, half a group
    lines[5] = ",".join(cells)
    cells = lines[7].split(",")
    cells[4:7] = ["", "", ""]  # line 8: left shoulder not seen: a row with reason no_skeleton
    lines[7] = ",".join(cells)
    lines[9] = lines[9] + ",1"  # line 10: one cell too many
    src.write_text("\n".join(lines) + "\n")
    res = _run(str(src), "-o", str(out))
    assert res.exit_code == 0
    assert ":4:" in res.stderr
    assert ":6:" in res.stderr
    assert ":10:" in res.stderr
    assert "3 bad rows" in res.stderr
    rows = _read(out)
    assert len(rows) == len(lines) - 1 - 3
    missing = [r for r in rows if r["reason"] == "no_skeleton"]
    assert len(missing) == 1
    assert missing[0]["user_distance"] == "nan"


@pytest.mark.parametrize(
    ("content", "args", "message"),
    [
        ("t,a\n0,1\n", [], "neither wrist_x"),
        ("", [], "empty"),
        ("t,wrist_x\n", ["--upper-arm", "0"], "upper_arm"),
    ],
)
def test_bad_input_exits_2(tmp_path, content, args, message):
    src = tmp_path / "bad.csv"
    src.write_text(content)
    res = _run(str(src), "-o", str(tmp_path / "o.csv"), *args)
    assert res.exit_code == 2
    assert message in res.stderr


def test_missing_file_and_output_exit_2(tmp_path):
    assert _run(str(tmp_path / "nope.csv"), "-o", str(tmp_path / "o.csv")).exit_code == 2
    assert _run(str(tmp_path / "nope.csv")).exit_code == 2


def test_sensor_form_runs_the_fusion(tmp_path):
    q = np.array([0.2, -0.6, 0.1, 0.9, 0.2, 0.4, 0.0, 0.0])
    T = forward_kinematics(THESIS_LEAD, q)
    wrist = T[:3, 3]
    right = wrist - np.array([0.0, math.hypot(0.3, 0.27), 0.0])
    left = right - np.array([0.4, 0.0, 0.0])
    torso = (left + right) / 2 - np.array([0.0, 0.0, 0.3])
    f_b = T[:3, :3].T @ np.array([0.0, 0.0, 9.80665])
    counts = angles_to_counts(q)
    header = ["t"]
    for j in ("left_shoulder", "right_shoulder", "torso"):
        header += [f"{j}_{a}" for a in "xyz"]
    header += [f"enc_{k}" for k in range(1, 9)] + [
        "gyr_x",
        "gyr_y",
        "gyr_z",
        "acc_x",
        "acc_y",
        "acc_z",
    ]
    rows = []
    for k in range(251):  # 1 s at 250 Hz; IMU every 2.5 rows ≈ 100 Hz, skeleton ≈ 30 Hz
        t = k / 250
        row = [f"{t:.6f}"] + [""] * (len(header) - 1)
        if k % 8 == 0:
            row[1:10] = [f"{v:.6f}" for v in np.concatenate([left, right, torso])]
        row[10:18] = [str(c) for c in counts]
        if k % 5 in (0, 3):
            row[18:24] = ["0", "0", "0"] + [f"{v:.6f}" for v in f_b]
        rows.append(row)
    rows.append(["0.1"] + [""] * 9 + [str(c) for c in counts] + [""] * 6)  # late: 0.9 s back
    src, out = tmp_path / "s.csv", tmp_path / "o.csv"
    with src.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(rows)
    res = _run(str(src), "-o", str(out), "--rate", "20")
    assert res.exit_code == 0, res.output
    assert ":253:" in res.stderr
    assert "late" in res.stderr
    got = _read(out)
    assert len(got) == 21  # 0, 0.05, ..., 1.0 s
    tail = got[-5:]
    assert all(r["reason"] == "open" and r["gate"] == "1" for r in tail)
    assert all(abs(float(r["speed_command"])) < 5e-3 for r in tail)
    expected = np.linalg.norm(left + right + torso) / 3
    assert float(tail[-1]["user_distance"]) == pytest.approx(expected, abs=1e-6)
