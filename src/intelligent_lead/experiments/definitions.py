"""The thesis's chapter-5 experiments as data (thesis ch. 5).

Each :class:`ExperimentDefinition` says which shipped scenario it runs, in which drive mode,
with which user behaviour, how it ends (:class:`StopRule`), how many seeded runs it makes
and which controller settings it uses. The runner (:mod:`intelligent_lead.experiments.runner`)
turns one into a simulated closed-loop run; the thesis's numbers and the targets live in
:mod:`intelligent_lead.report.reference`.

========================  =====  ==================  ===========  =================
name                      §      mode                user         ends when
========================  =====  ==================  ===========  =================
``sensor-outputs``        5.1    (robot still)       GESTURES     script over
``obstacle-avoidance``    5.2    AUTONOMOUS          none         waypoints done ×2 runs
``joystick``              5.3    MOBILE_JOYSTICK     LEADER       leader's laps done
``collaboration``         5.4    COLLABORATION       LEADER       waypoints done
``guide-dog``             5.5    GUIDE_DOG           FOLLOWER     waypoints done
========================  =====  ==================  ===========  =================

Experiment 5.1 keeps the robot still: it is run in MOBILE_JOYSTICK mode (the lead's
commands are computed as in any mode) with the wheels held at zero by the runner, the
thesis's "robot still" set-up.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from enum import Enum

from intelligent_lead.messages import DriveMode
from intelligent_lead.navigation.control import ObstacleSlowing, PDGains
from intelligent_lead.navigation.safety import UserPathModel
from intelligent_lead.runtime.configure import (
    Overrides,
    merge_overrides,
    scenario_system_config,
)
from intelligent_lead.runtime.system import SystemConfig
from intelligent_lead.sim.camera_mount import PanMountConfig
from intelligent_lead.sim.scenario import Scenario
from intelligent_lead.sim.sensors_skeleton import SkeletonCameraConfig
from intelligent_lead.sim.simulation import SensorSuite
from intelligent_lead.sim.user import (
    GestureSegment,
    LeaderConfig,
    UserBehaviour,
    UserConfig,
    experiment_5_1_script,
)

__all__ = [
    "DEFINITIONS",
    "ExperimentDefinition",
    "StopRule",
    "definition_for_scenario",
    "experiment_system_config",
    "gesture_windows",
    "system_config_for_scenario",
]


class StopRule(Enum):
    """When a run ends (besides reaching the scenario's duration)."""

    GOAL = "goal"
    """The system reports the waypoint sequence finished."""
    LAPS = "laps"
    """The LEADER user has walked all its laps (joystick: the robot has no waypoints)."""
    SCRIPT = "script"
    """The gesture script is over."""
    DURATION = "duration"
    """Only the scenario's (or the caller's) duration."""


@dataclass(frozen=True, slots=True)
class ExperimentDefinition:
    """One chapter-5 experiment.

    Attributes:
        name: the ``ilead run`` name.
        title: human-readable title.
        section: thesis section.
        scenario: shipped scenario name (``sim/scenarios/<scenario>.toml``).
        mode: drive mode (None: the scenario's).
        behaviour: user behaviour (None: the scenario's).
        with_user: False runs without a user.
        gestures: the 5.1 gesture script (None: no script).
        stop: when the run ends early.
        runs: seeded runs (seed, seed + 1, ...): 2 for the repeatability of 5.2.
        hold_still: wheels held at zero whatever the controller says (5.1).
        overrides: what this experiment sets on top of the robot's configuration
            (:func:`~intelligent_lead.runtime.configure.build_system_config`): field names
            or dotted paths of ``SystemConfig``, e.g. ``"controller.max_angular"``. A
            smaller ``reach_radius`` makes the robot drive closer to the waypoints on its
            estimated pose; the metrics judge against the configuration's tolerance.
        settle: seconds run on after the stop rule fired (the robot comes to rest), s.
        max_duration: cap on the scenario's duration, s (None: the scenario's).
        user: the simulated user (None: the defaults with the scenario's speed limit).
        skeleton: the skeleton camera (None: the default fixed camera); the user-steered
            experiments put it on a pan mount that keeps the user in view.
        notes: how this set-up differs from the thesis's (printed in the report).
        layout_notes: notes on the shipped scenario's layout (where its walls and
            obstacles were placed and why), printed only when that scenario runs: a
            ``--scenario`` file has its own layout.
    """

    name: str
    title: str
    section: str
    scenario: str
    mode: DriveMode | None = None
    behaviour: UserBehaviour | None = None
    with_user: bool | None = None
    gestures: tuple[GestureSegment, ...] | None = None
    stop: StopRule = StopRule.GOAL
    runs: int = 1
    hold_still: bool = False
    overrides: Mapping[str, object] = field(default_factory=dict)
    settle: float = 0.0
    max_duration: float | None = None
    user: UserConfig | None = None
    skeleton: SkeletonCameraConfig | None = None
    notes: tuple[str, ...] = ()
    layout_notes: tuple[str, ...] = ()

    def sensor_suite(self) -> SensorSuite:
        """The simulated sensors of this experiment (the skeleton camera may differ)."""
        if self.skeleton is None:
            return SensorSuite()
        return SensorSuite(skeleton=self.skeleton)

    def script_end(self) -> float:
        """End of the gesture script, s (0 without one)."""
        if not self.gestures:
            return 0.0
        return max(g.start + g.duration for g in self.gestures)


_GESTURE_EXPECT = {
    "speed_up": "speed+",
    "slow_down": "speed-",
    "left": "turn+",
    "right": "turn-",
    "bend": "gated",
    "lower_wrist": "gated",
}


def gesture_windows(
    script: tuple[GestureSegment, ...], margin: float = 0.25
) -> tuple[tuple[str, float, float, str], ...]:
    """The middle of each gesture (a ``margin`` fraction cut off at both ends, where the
    gesture ramps in and out) with the expected lead reaction.

    Args:
        script: the gesture segments.
        margin: fraction of each segment's duration skipped at its start and at its end.
    """
    out = []
    for seg in script:
        cut = margin * seg.duration
        expect = _GESTURE_EXPECT[seg.gesture.value]
        out.append((seg.gesture.value, seg.start + cut, seg.start + seg.duration - cut, expect))
    return tuple(out)


_SCRIPT = experiment_5_1_script()

_GUIDE_OVERRIDES: Mapping[str, object] = dict(
    {
        "controller.max_angular": 0.6,
        "controller.heading_gains": PDGains(1.0, 0.05),
        "controller.turn_slowdown": False,
        "controller.max_linear_accel": 0.4,
        "reach_radius": 0.08,
    }
)
"""Guide-dog and collaboration controller (tuned here, seeds 0 and 1): turning at most
0.6 rad/s keeps the user inside the skeleton camera's 57° view in the turns (faster turns
lose the user → NO_USER → stop); accelerating at most 0.4 m/s² and not slowing in turns
keeps the follower's distance within ±0.05 m of 0.8 m (the user has a reaction delay);
a reach radius of 0.08 m brings the robot within the 0.15 m target on its estimated pose."""
_PAN_CAMERA = SkeletonCameraConfig(mount=PanMountConfig())
"""The user-steered experiments keep the user in view with a pan mount under the skeleton
camera (the thesis's future work, §6.3); ``--ablation camera-mount`` compares it with the
fixed camera."""
_CREEP: Mapping[str, object] = {
    "safety.obstacle_creep_speed": 0.1,
    "safety.user_path": UserPathModel.PURSUIT,
}
"""Where the user steers, a robot stopped beside an obstacle may creep on at 0.1 m/s (the
supervisor's ``obstacle_creep_speed``) while the user steers it away, and the user's
corridor is predicted as the simulated user walks, straight toward the lead base's track at
arm's length (``UserPathModel.PURSUIT``): the TRACK model's corridor runs round the arc the
lead base swept while the robot turned on the spot, which held the robot beside a cylinder
for good."""
_GUIDE_CREEP: Mapping[str, object] = {"safety.obstacle_creep_speed": 0.1}
"""The guide dog steers itself, but a robot that ends a turn with a wall inside its stop
zone beside it (an overshoot at a corridor's corner) is as stuck as one the user steers:
only turning is allowed, and it already faces the way on. Creeping forward at 0.1 m/s
while nothing of the zone lies ahead of its body moves it along or away from the
obstacle, never toward it; VFH+ then steers it clear."""
_GAP_VFH: Mapping[str, object] = {
    "vfh.gap_safety_distance": 0.05,
    "controller.obstacle_slowing": ObstacleSlowing.LIMIT,
}
"""Collaboration drives the room of experiment 5.2 with VFH+ as obstacle avoidance does,
and needs its gap-aware look (``navigation.vfh_gap``) in the same 1.3 m gap between C4 and
the east desk: with the full enlargement the valley toward P3 closes and reopens there,
the choice flipped between it and a valley behind the robot, and the robot turned back and
forth on the spot at the NE corner for tens of seconds (losing the user's torso inside the
skeleton camera's minimum depth). Near the furniture VFH+'s speed factor bounds the
speed (``ObstacleSlowing.LIMIT``, factor × cruise speed) instead of scaling the user's
request: scaled, it compounds through the user's walking speed and the robot crawled down
the gap at 1–2 cm/s whatever the user pushed (seeds 0 and 2 needed 115 s from P2 to P3)."""
_COLLABORATING_USER = UserConfig(leader=LeaderConfig(pass_radius=0.12, corner_cut=0.0))
"""In collaboration the robot drives to each point itself: the person aims it at the point
(no corner cutting) and moves on only once it is there. The push is the mobile joystick's
gentle 0.4 m per m/s: with the VFH+ factor as a speed bound (``ObstacleSlowing.LIMIT``)
the push integrates into the robot's speed as it does there (under the bound), and the
firmer 0.6 m per m/s that made up for a *scaled* speed surged the robot to 0.38 m/s out
of the first corner (the user's distance fell to 0.61 m)."""
_COMMON = (
    "Robot, user and sensors are simulated (sim.*): the user is a kinematic walker with a "
    "reaction delay holding the handle, not a person; the thesis's hardware numbers set "
    "the sensor models.",
    "The thesis's distances are the lead's own measurement O_D (it had no ground truth); "
    "the table gives both our true distance and our O_D beside them.",
)

DEFINITIONS: dict[str, ExperimentDefinition] = {
    "sensor-outputs": ExperimentDefinition(
        name="sensor-outputs",
        title="Sensor outputs: the lead's values and gate with the robot still",
        section="5.1",
        scenario="sensor_outputs",
        mode=DriveMode.MOBILE_JOYSTICK,
        behaviour=UserBehaviour.GESTURES,
        gestures=_SCRIPT,
        stop=StopRule.SCRIPT,
        hold_still=True,
        settle=2.0,
        notes=(
            *_COMMON,
            "The gesture script (order, 3 s holds with 3 s rests) is chosen here; the thesis "
            "describes the gestures but not their timing.",
            "The robot is held still by zeroing its wheel commands; the lead runs as in the "
            "mobile-joystick mode.",
        ),
    ),
    "obstacle-avoidance": ExperimentDefinition(
        name="obstacle-avoidance",
        title="Obstacle avoidance: autonomous round trip around four cylinders, twice",
        section="5.2",
        scenario="obstacle_avoidance",
        mode=DriveMode.AUTONOMOUS,
        with_user=False,
        stop=StopRule.GOAL,
        runs=2,
        overrides=dict(
            {
                "controller.feedforward": False,
                "controller.cruise_speed": 0.3,
                "controller.max_angular": 0.6,
                "controller.heading_gains": PDGains(1.0, 0.05),
                "reach_radius": 0.08,
                "vfh.gap_safety_distance": 0.05,
            }
        ),
        notes=(
            "Robot and sensors are simulated; no user takes part (as in the thesis).",
            "Repeatability is measured between two runs with different seeds (sensor noise, "
            "floor), where the thesis compares two real runs.",
        ),
        layout_notes=(
            "The clutter outside the waypoint square (desks, chairs) is placed here; the "
            "thesis only says it is there.",
        ),
    ),
    "joystick": ExperimentDefinition(
        name="joystick",
        title="Mobile joystick: the user steers with the lead (laps of 120 s and 80 s)",
        section="5.3",
        scenario="joystick",
        mode=DriveMode.MOBILE_JOYSTICK,
        behaviour=UserBehaviour.LEADER,
        stop=StopRule.LAPS,
        settle=2.0,
        skeleton=_PAN_CAMERA,
        overrides=_CREEP,
        notes=(
            *_COMMON,
            "The simulated user walks behind the robot and steers it with the Fig. 4.1 "
            "gestures: it watches the robot (0.35 s visuomotor delay), aims it 0.9 m ahead "
            "along the route and around the cylinders, and pushes for the lap's pace; the "
            "thesis's user steered by floor marks from behind the robot.",
            "The skeleton camera sits on a pan mount that tracks the torso (thesis §6.3 "
            "future work); the thesis's camera was fixed.",
        ),
    ),
    "collaboration": ExperimentDefinition(
        name="collaboration",
        title="Collaboration: user commands, pose, waypoints and VFH+ together",
        section="5.4",
        scenario="collaboration",
        mode=DriveMode.COLLABORATION,
        behaviour=UserBehaviour.LEADER,
        stop=StopRule.GOAL,
        overrides=merge_overrides(_GUIDE_OVERRIDES, _CREEP, _GAP_VFH),
        user=_COLLABORATING_USER,
        skeleton=_PAN_CAMERA,
        notes=(
            *_COMMON,
            "The user knows the robot's route (one lap, 120 s), watches the robot and "
            "corrects it toward each point with the Fig. 4.1 gestures; the thesis's user "
            "gave commands at will.",
            "The skeleton camera sits on a pan mount that tracks the torso (thesis §6.3 "
            "future work); the thesis's camera was fixed.",
        ),
    ),
    "guide-dog": ExperimentDefinition(
        name="guide-dog",
        title="Guide-dog emulation: the robot leads the user to the target",
        section="5.5",
        scenario="guide_dog",
        mode=DriveMode.GUIDE_DOG,
        behaviour=UserBehaviour.FOLLOWER,
        stop=StopRule.GOAL,
        overrides=merge_overrides(_GUIDE_OVERRIDES, _GUIDE_CREEP),
        notes=_COMMON,
        layout_notes=(
            "The thesis gives the points, not the walls: the room is placed so that the "
            "user fits behind the start and the robot can pass O1 on its west side (see the "
            "comment in sim/scenarios/guide_dog.toml).",
            "O2 is not legible in the thesis (docs/errata.md E12); it is placed at (3.2, 2.2), "
            "clear of every leg.",
            "The via point (1.0, 2.5) follows docs/errata.md E11 (printed once as (2.5, 1.0)).",
        ),
    ),
}
"""The five single experiments, by ``ilead run`` name."""


def definition_for_scenario(name: str) -> ExperimentDefinition | None:
    """The experiment that runs the shipped scenario ``name`` (None: no experiment does)."""
    for definition in DEFINITIONS.values():
        if definition.scenario == name:
            return definition
    return None


def experiment_system_config(
    definition: ExperimentDefinition,
    scenario: Scenario,
    *,
    overrides: Overrides | None = None,
) -> SystemConfig:
    """The configuration ``ilead run <definition>`` runs on ``scenario``: the one builder
    with the experiment's mode and overrides, then the caller's (e.g. an ablation's)."""
    return scenario_system_config(
        scenario,
        definition.mode,
        overrides=merge_overrides(definition.overrides, overrides),
    )


def system_config_for_scenario(
    scenario: Scenario,
    mode: DriveMode | None = None,
    *,
    overrides: Overrides | None = None,
    plan_routes: bool = True,
) -> SystemConfig:
    """The configuration of a scenario as its experiment runs it.

    The robustness study, ``ilead sweep``, ``ilead monitor``, ``ilead replay`` and ``ilead
    live`` use this, so they run the robot ``ilead run`` reports on: the experiment that
    runs ``scenario`` (by name) gives the mode and overrides; a scenario no experiment runs
    gets the robot's configuration alone. A ``mode`` other than the experiment's drops the
    experiment's overrides (they were tuned for its mode).
    """
    definition = definition_for_scenario(scenario.name)
    own: Overrides = {}
    if definition is not None and (mode is None or mode is (definition.mode or mode)):
        own = definition.overrides
        mode = mode or definition.mode
    return scenario_system_config(
        scenario, mode, overrides=merge_overrides(own, overrides), plan_routes=plan_routes
    )
