"""The compiled ray cast against closed forms, and its two implementations against each other.

Closed forms: a ray perpendicular to a wall hits it at the wall's distance; a ray from a
circle's centre leaves it at the radius; a ray aimed at a circle's centre from outside
hits at the distance minus the radius; a ray rising over a wall misses it.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.typing import NDArray

from intelligent_lead.sim._ray_kernels import cast_shapes

F = NDArray[np.float64]
PATHS = ("compiled", "numpy")


def _cast(
    path: str,
    origin: tuple[float, float] | F,
    angles: F,
    segments: F,
    cylinders: F,
    z0: float | None = None,
    slopes: F | None = None,
) -> F:
    """Distances for segments rows (x0, y0, x1, y1, h) and cylinders rows (x, y, r, h)."""
    org = np.asarray(origin, dtype=np.float64).reshape(-1, 2)
    n = angles.size
    out = np.empty(n)
    args = (
        org[:, 0].copy(),
        org[:, 1].copy(),
        angles,
        z0 is not None,
        0.0 if z0 is None else z0,
        np.zeros(n) if slopes is None else slopes,
        segments[:, 0:2].copy(),
        (segments[:, 2:4] - segments[:, 0:2]).copy(),
        segments[:, 4].copy(),
        cylinders[:, 0:2].copy(),
        cylinders[:, 2] ** 2,
        cylinders[:, 3].copy(),
        out,
    )
    if path == "compiled":
        cast_shapes(*args)
    else:
        cast_shapes.numpy(*args)
    return out


@pytest.mark.parametrize("path", PATHS)
def test_closed_forms(path: str) -> None:
    wall = np.array([[3.0, -5.0, 3.0, 5.0, 2.0]])  # x = 3, 2 m high
    none = np.zeros((0, 4))
    # perpendicular to the wall from (1, y): 2 m; a ray away from it: no hit
    got = _cast(path, (1.0, 0.4), np.array([0.0, math.pi]), wall, none)
    assert got[0] == pytest.approx(2.0, abs=1e-15)
    assert got[1] == math.inf
    # 45° toward the wall: 2√2
    got = _cast(path, (1.0, 0.0), np.array([math.pi / 4]), wall, none)
    assert got[0] == pytest.approx(2.0 * math.sqrt(2.0), rel=1e-15)
    circle = np.array([[0.0, 0.0, 0.5, 1.0]])
    no_walls = np.zeros((0, 5))
    angles = np.linspace(-math.pi, math.pi, 17)
    # from the centre every ray leaves at the radius
    np.testing.assert_allclose(_cast(path, (0.0, 0.0), angles, no_walls, circle), 0.5, rtol=1e-15)
    # from outside, aimed at the centre: distance − radius
    got = _cast(path, (2.0, 0.0), np.array([math.pi]), no_walls, circle)
    assert got[0] == pytest.approx(1.5, abs=1e-15)
    # 3-D: a ray rising at 0.5 from 1.8 m clears the 2 m wall 2 m away (it is at 2.8 m)
    got = _cast(path, (1.0, 0.0), np.array([0.0]), wall, none, z0=1.8, slopes=np.array([0.5]))
    assert got[0] == math.inf
    got = _cast(path, (1.0, 0.0), np.array([0.0]), wall, none, z0=0.3, slopes=np.array([0.1]))
    assert got[0] == pytest.approx(2.0, abs=1e-15)


@pytest.mark.parametrize("three_d", [False, True])
@pytest.mark.parametrize("shared", [True, False])
def test_compiled_equals_numpy(three_d: bool, shared: bool) -> None:
    rng = np.random.default_rng(41)
    for _ in range(20):
        segs = np.column_stack([rng.uniform(-4, 4, (6, 4)), rng.uniform(0.2, 2.0, 6)])
        segs[0, 2:4] = segs[0, 0:2] + [1.0, 0.0]  # an axis-aligned wall: parallel rays
        cyls = np.column_stack(
            [rng.uniform(-3, 3, (4, 2)), rng.uniform(0.1, 0.8, 4), rng.uniform(0.2, 2.0, 4)]
        )
        n = 361
        angles = np.linspace(-math.pi, math.pi, n)  # includes 0 and ±π (parallel rays)
        # a shared origin inside a cylinder, or one origin per ray
        origin = cyls[0, :2] + 0.5 * cyls[0, 2] if shared else rng.uniform(-3, 3, (n, 2))
        z0 = float(rng.uniform(0.1, 1.5)) if three_d else None
        slopes = rng.uniform(-0.3, 0.3, n) if three_d else None
        a = _cast("compiled", origin, angles, segs, cyls, z0, slopes)
        b = _cast("numpy", origin, angles, segs, cyls, z0, slopes)
        np.testing.assert_array_equal(a, b)
        assert np.isfinite(a).any()
