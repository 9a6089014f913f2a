"""OpenNI2/NiTE2 skeleton tracking, the thesis's own stack (Kinect v1, Xtion, Orbbec Astra).

Uses the ``openni`` Python bindings (``pip install 'intelligent-lead[drivers]'``), which
load the native ``libOpenNI2`` and ``libNiTE2`` at run time; both are imported only when a
source is opened, and a missing package or missing native libraries is a
:class:`~intelligent_lead.errors.DeviceError` saying which. Each
``UserTracker.read_frame()`` is one tracker frame: new users get skeleton tracking
started, users whose skeleton is *tracked* report head, shoulders, torso and hands
(NiTE's hands are the wrists) with NiTE's position confidence, in NiTE world coordinates
(mm, x right, y up, z along the optical axis: :attr:`TrackerAxes.OPENNI`); the frame's
µs timestamp is the tracker clock.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from types import ModuleType, TracebackType
from typing import Any

import numpy as np

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers._common import Clock, DecoderStats, MonotonicClock
from intelligent_lead.io.drivers.skeleton import (
    SkeletonConverter,
    SkeletonSourceConfig,
    SkeletonSourceStats,
    TrackedUser,
    TrackerAxes,
    TrackerFrame,
)
from intelligent_lead.messages import InputMessage, Joint

__all__ = ["NITE_JOINTS", "OpenNISkeletonSource", "load_nite"]

NITE_JOINTS: dict[str, Joint] = {
    "NITE_JOINT_HEAD": Joint.HEAD,
    "NITE_JOINT_LEFT_SHOULDER": Joint.LEFT_SHOULDER,
    "NITE_JOINT_RIGHT_SHOULDER": Joint.RIGHT_SHOULDER,
    "NITE_JOINT_TORSO": Joint.TORSO,
    "NITE_JOINT_LEFT_ELBOW": Joint.LEFT_ELBOW,
    "NITE_JOINT_RIGHT_ELBOW": Joint.RIGHT_ELBOW,
    "NITE_JOINT_LEFT_HAND": Joint.LEFT_WRIST,
    "NITE_JOINT_RIGHT_HAND": Joint.RIGHT_WRIST,
}
"""NiTE2 joint-type names → :class:`Joint`."""

_SKELETON_TRACKED = "NITE_SKELETON_TRACKED"


def load_nite(library_dir: str | None = None) -> ModuleType:
    """Import ``openni.nite2`` and load the native libraries.

    Raises:
        DeviceError: the ``openni`` package is missing, or libOpenNI2/libNiTE2 cannot be
            loaded (the message lists where they were looked for).
    """
    try:
        from openni import nite2, openni2  # type: ignore[import-untyped,import-not-found,unused-ignore]
    except ImportError:
        raise DeviceError(
            "skeleton openni: the 'openni' package is not installed "
            "(pip install 'intelligent-lead[drivers]')"
        ) from None
    try:
        if library_dir is None:
            openni2.initialize()
            nite2.initialize()
        else:
            openni2.initialize(library_dir)
            nite2.initialize(library_dir)
    except Exception as exc:  # the bindings raise their own InitializationError
        text = " ".join(str(exc).split())
        raise DeviceError(
            "skeleton openni: the native OpenNI2/NiTE2 libraries could not be loaded "
            f"(install OpenNI2 and NiTE2, or give openni://LIBRARY_DIR): {text}"
        ) from None
    module: ModuleType = nite2
    return module


class OpenNISkeletonSource:
    """NiTE2's user tracker as a live skeleton source.

    Args:
        config: mount, confidence, timeout.
        clock: host clock.
        nite: the ``openni.nite2`` module (default: :func:`load_nite`); anything with the
            same ``UserTracker``/``JointType`` interface works (tests pass a fake).
    """

    def __init__(
        self,
        config: SkeletonSourceConfig | None = None,
        clock: Clock | None = None,
        nite: Any = None,
        library_dir: str | None = None,
    ) -> None:
        self.config = config or SkeletonSourceConfig()
        self._clock = clock or MonotonicClock()
        self._nite = nite if nite is not None else load_nite(library_dir)
        try:
            self._tracker = self._nite.UserTracker.open_any()
        except Exception as exc:  # no device plugged in: the bindings' own error
            raise DeviceError(f"skeleton openni: no depth camera could be opened: {exc}") from None
        self._joint_types = [
            (getattr(self._nite.JointType, name), joint) for name, joint in NITE_JOINTS.items()
        ]
        self._converter = SkeletonConverter(self.config, self._clock)
        self._closed = False
        self._last_frame_t = self._clock.now()

    @property
    def skeleton_stats(self) -> SkeletonSourceStats:
        """The converter's counters."""
        return self._converter.stats

    @property
    def stats(self) -> DecoderStats:
        """Frames as decoder counters (for the Device protocol)."""
        return DecoderStats(frames_ok=self._converter.stats.frames)

    def _frame(self) -> TrackerFrame:
        try:
            frame = self._tracker.read_frame()
        except Exception as exc:
            raise DeviceError(f"skeleton openni: reading a frame failed: {exc}") from None
        users = []
        for user in frame.users:
            if user.is_new():
                self._tracker.start_skeleton_tracking(user.id)
            skeleton = user.skeleton
            if str(getattr(skeleton.state, "name", skeleton.state)) != _SKELETON_TRACKED:
                continue
            joints = {}
            for joint_type, joint in self._joint_types:
                j = skeleton.joints[joint_type]
                p = j.position
                joints[joint] = (
                    np.array([p.x, p.y, p.z], dtype=np.float64) / 1000.0,
                    float(j.positionConfidence),
                )
            users.append(TrackedUser(int(user.id), joints))
        return TrackerFrame(float(frame.timestamp) / 1e6, TrackerAxes.OPENNI, tuple(users))

    def poll(self, timeout: float | None = None) -> list[InputMessage]:
        """The next tracker frame's skeleton (NiTE blocks until a frame is ready, ≈ 33 ms).

        Raises:
            DeviceError: closed, or the tracker failed.
        """
        if self._closed:
            raise DeviceError("skeleton openni: source is closed")
        msg = self._converter.convert(self._frame())
        self._last_frame_t = self._clock.now()
        return [] if msg is None else [msg]

    def messages(self) -> Iterator[InputMessage]:
        """All skeletons until :meth:`close`."""
        while not self._closed:
            yield from self.poll()

    def close(self) -> None:
        """Shut the tracker down (idempotent)."""
        if self._closed:
            return
        self._closed = True
        with contextlib.suppress(Exception):
            self._tracker.close()

    def __enter__(self) -> OpenNISkeletonSource:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
