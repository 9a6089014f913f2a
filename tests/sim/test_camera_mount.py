"""The pan mount under the skeleton camera: it keeps a user beside the robot in view,
within its rate limit and after its latency; the fixed camera loses that user."""

from __future__ import annotations

import math

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.messages import Joint
from intelligent_lead.sim.camera_mount import CameraMount, PanMountConfig
from intelligent_lead.sim.sensors_skeleton import SkeletonCamera, SkeletonCameraConfig

RATE = 30.0


def _torso_at(azimuth: float, depth: float = 1.5) -> dict[Joint, np.ndarray]:
    """A torso at ``azimuth`` (rad) from the fixed camera's axis (camera at the origin,
    looking along world +x), at camera height."""
    return {Joint.TORSO: np.array([depth * math.cos(azimuth), depth * math.sin(azimuth), 0.0])}


def _frames(camera: SkeletonCamera, azimuth: float, seconds: float) -> list[bool]:
    eye = np.eye(4)
    seen = []
    for k in range(round(seconds * RATE)):
        frame = camera.measure(k / RATE, _torso_at(azimuth), eye, eye)
        seen.append(frame is not None and Joint.TORSO in frame.joints)
    return seen


def _camera(mount: PanMountConfig | None) -> SkeletonCamera:
    cfg = SkeletonCameraConfig(dropout_probability=0.0, mount=mount)
    return SkeletonCamera(cfg, np.random.default_rng(0))


def test_pan_mount_keeps_a_user_walking_out_of_the_fixed_view() -> None:
    # the user starts inside the view (20°) and steps to 45° (outside the 28.5° half-view)
    for mount, expect in ((None, False), (PanMountConfig(), True)):
        camera = _camera(mount)
        _frames(camera, math.radians(20.0), 1.0)
        seen = []
        eye = np.eye(4)
        for k in range(round(3.0 * RATE)):
            t = 1.0 + k / RATE
            a = math.radians(20.0 + min(25.0, 25.0 * k / (0.5 * RATE)))  # 50°/s, over 0.5 s
            frame = camera.measure(t, _torso_at(a), eye, eye)
            seen.append(frame is not None)
        assert seen[-1] is expect
    assert camera.pan == pytest.approx(math.radians(45.0), abs=math.radians(3.0))


def test_pan_rate_and_latency_limits() -> None:
    cfg = PanMountConfig(latency=0.1, max_rate=math.radians(60.0))
    mount = CameraMount(cfg)
    eye = np.eye(4)
    mount.advance(0.0, eye)
    mount.sighted(0.0, np.array([1.0, math.tan(math.radians(25.0)), 0.0]))  # 25° off axis
    pans = []
    for k in range(1, 31):
        mount.advance(k / RATE, eye)
        pans.append(mount.pan)
    steps = np.diff([0.0, *pans])
    assert np.all(np.abs(steps) <= cfg.max_rate / RATE + 1e-12)
    assert pans[1] == 0.0  # 2/30 s < latency: the command has not arrived
    assert pans[-1] > 0.0


def test_feedforward_holds_the_camera_s_world_heading_while_the_base_turns() -> None:
    mount = CameraMount(PanMountConfig(gain=1e-6, max_rate=10.0, max_acceleration=1e6))
    yaw_rate = 0.5
    for k in range(31):
        yaw = yaw_rate * k / RATE
        pose = np.eye(4)
        pose[:2, :2] = [[math.cos(yaw), -math.sin(yaw)], [math.sin(yaw), math.cos(yaw)]]
        mount.advance(k / RATE, pose)
    # after 1 s the base has turned 0.5 rad; the camera turned back by the same
    assert mount.pan == pytest.approx(-0.5, abs=1e-5)


def test_mount_config_rejects_bad_values() -> None:
    with pytest.raises(ConfigurationError, match="max_rate"):
        PanMountConfig(max_rate=0.0)
    with pytest.raises(ConfigurationError, match="latency"):
        PanMountConfig(latency=-1.0)
