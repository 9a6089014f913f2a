"""``ilead kinematics`` prints the thesis lead's reference pose and refuses bad input."""

from __future__ import annotations

from typer.testing import CliRunner

from intelligent_lead.cli.main import app


def test_default_pose_matches_reference() -> None:
    result = CliRunner().invoke(app, ["kinematics"])
    assert result.exit_code == 0, result.output
    # Robotics Toolbox for Python 1.5.0 values at q = (0.1, …, 0.8) (tests/kinematics/test_dh.py)
    assert "+347.995 mm" in result.output
    assert "-413.708 mm" in result.output
    assert "3.494377e-03" in result.output
    assert "1-σ" in result.output


def test_modified_at_zero() -> None:
    result = CliRunner().invoke(app, ["kinematics", "--joints", "0,0,0,0,0,0,0,0", "--modified"])
    assert result.exit_code == 0, result.output
    assert "+660.000 mm" in result.output
    assert "modified" in result.output


def test_bad_joints_exit_2() -> None:
    result = CliRunner().invoke(app, ["kinematics", "--joints", "1,2"])
    assert result.exit_code == 2
    assert "needs 8 values" in result.output
    result = CliRunner().invoke(app, ["kinematics", "--joints", "a,b,c,d,e,f,g,h"])
    assert result.exit_code == 2
