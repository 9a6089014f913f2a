"""run_one: parameters reach the run, errors become results, obstacle layouts are valid."""

from __future__ import annotations

import math

import numpy as np

from intelligent_lead.experiments.robustness import system_config
from intelligent_lead.sim.faults import FaultKind, FaultSpec
from intelligent_lead.sim.scenario import load_scenario
from intelligent_lead.studies.runner import (
    START_KEEPOUT,
    WAYPOINT_KEEPOUT,
    RunStatus,
    build_config,
    random_cylinders,
    run_one,
)
from intelligent_lead.studies.spec import RunSpec


def _spec(params: dict[str, float | str], faults: tuple[FaultSpec, ...] = ()) -> RunSpec:
    return RunSpec("guide-dog", "guide_dog", 0.5, 3, tuple(sorted(params.items())), faults)


def test_parameters_reach_the_configuration() -> None:
    cfg = build_config(
        _spec(
            {
                "user.upper_arm": 0.33,
                "sensors.noise_scale": 2.0,
                "laser.dropout_probability": 0.01,
                "controller.heading_kp": 2.5,
                "safety.deceleration": 1.2,
                "terrain.roughness": 0.7,
            }
        )
    )
    assert cfg.user is not None
    assert cfg.user.upper_arm == 0.33
    assert cfg.sensors.laser.sigma_near == 2.0 * 0.03
    assert cfg.sensors.landmark.position_std == 2.0 * 0.015
    assert cfg.sensors.laser.dropout_probability == 0.01
    on_board = system_config(cfg)
    assert on_board.controller.heading_gains.kp == 2.5
    assert on_board.safety.deceleration == 1.2
    assert cfg.roughness == 0.7


def test_a_short_run_succeeds_and_a_bad_one_is_an_error_result() -> None:
    ok = run_one(_spec({}, (FaultSpec(FaultKind.LASER_MISSING, 0.2, 0.2),)))
    assert ok.status is RunStatus.OK, ok.error
    assert ok.metrics["ticks"] == 10  # 0.5 s at 20 Hz
    assert ok.metrics["faults"][0]["affected"] > 0
    bad = run_one(_spec({"user.upper_arm": -1.0}))
    assert bad.status is RunStatus.ERROR
    assert "Traceback" in bad.error
    assert "ConfigurationError" in bad.error
    assert bad.run_id == _spec({"user.upper_arm": -1.0}).run_id


def test_random_obstacles_are_clear_of_start_and_waypoints_and_deterministic() -> None:
    sc = load_scenario("guide_dog")
    a = random_cylinders("guide_dog", 3, 0.25, np.random.default_rng(1))
    b = random_cylinders("guide_dog", 3, 0.25, np.random.default_rng(1))
    assert a == b
    assert len(a) == 3
    x0, y0, x1, y1 = sc.world.bounds
    for x, y, r in a:
        assert math.dist((x, y), (sc.start.x, sc.start.y)) >= START_KEEPOUT
        assert all(math.dist((x, y), w) >= WAYPOINT_KEEPOUT for w in sc.waypoints)
        assert x0 + r <= x <= x1 - r
        assert y0 + r <= y <= y1 - r
    assert random_cylinders("guide_dog", 0, 0.25, np.random.default_rng(1)) == ()
