"""Occupancy grid conversions, inflation and the ROS map_server loader."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from intelligent_lead.errors import InvalidInputError, ScenarioError
from intelligent_lead.navigation.maps import (
    cluttered_map,
    corridor_map,
    dead_end_map,
    door_map,
    thesis_room_map,
    write_map_server,
)
from intelligent_lead.navigation.occupancy import (
    CellState,
    OccupancyGrid,
    inflate,
    load_map_server,
)


def _yaml(path: Path, image_name: str, **over: object) -> Path:
    meta: dict[str, object] = {
        "image": image_name,
        "resolution": 0.5,
        "origin": [1.0, -2.0, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    meta.update(over)
    lines = [f"{k}: {v}" for k, v in meta.items() if v is not None]
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


# 3 rows x 4 cols, first row is the TOP of the map. 0 = black = occupied,
# 254 = free, 205 = unknown (p = 50/255 = 0.196..., neither < 0.196 nor > 0.65).
PIXELS = [[0, 254, 254, 205], [254, 254, 0, 254], [254, 254, 254, 0]]


def _p2(path: Path) -> Path:
    body = "\n".join(" ".join(str(v) for v in row) for row in PIXELS)
    path.write_text(f"P2\n# comment\n4 3\n255\n{body}\n", encoding="ascii")
    return path


def test_world_cell_round_trip_with_rotated_origin() -> None:
    grid = OccupancyGrid(np.zeros((10, 20), dtype=np.uint8), 0.1, (1.0, 2.0, math.pi / 2))
    # Cell (row 3, col 5): grid x = 0.55, grid y = 0.35;
    # rotated by +90°: world = (1 − 0.35, 2 + 0.55).
    centre = grid.cell_to_world([3, 5])
    np.testing.assert_allclose(centre, [0.65, 2.55], atol=1e-12)
    np.testing.assert_array_equal(grid.world_to_cell(centre), [3, 5])


@given(
    st.integers(0, 49),
    st.integers(0, 29),
    st.floats(-3.0, 3.0),
    st.floats(-3.0, 3.0),
    st.floats(-3.1, 3.1),
)
def test_cell_to_world_to_cell_is_identity(
    row: int, col: int, ox: float, oy: float, yaw: float
) -> None:
    grid = OccupancyGrid(np.zeros((50, 30), dtype=np.uint8), 0.05, (ox, oy, yaw))
    np.testing.assert_array_equal(grid.world_to_cell(grid.cell_to_world([row, col])), [row, col])


def test_inflate_single_cell_counts_disc() -> None:
    data = np.zeros((11, 11), dtype=np.uint8)
    data[5, 5] = CellState.OCCUPIED
    grown = inflate(OccupancyGrid(data, 0.1), 0.25)
    # Integer offsets with i² + j² ≤ 6.25:
    # 1 + 4 (axis ±1) + 4 (axis ±2) + 4 (±1,±1) + 8 (±1,±2) = 21.
    assert int(grown.occupied.sum()) == 21
    assert grown.occupied[5, 7]
    assert not grown.occupied[7, 7]


def test_inflate_rejects_negative_radius() -> None:
    with pytest.raises(InvalidInputError, match="non-negative"):
        inflate(OccupancyGrid(np.zeros((3, 3), dtype=np.uint8), 0.1), -1.0)


def test_load_p2_flip_thresholds_origin(tmp_path: Path) -> None:
    _p2(tmp_path / "m.pgm")
    grid = load_map_server(_yaml(tmp_path / "m.yaml", "m.pgm"))
    assert grid.shape == (3, 4)
    assert grid.resolution == 0.5
    assert grid.origin == (1.0, -2.0, 0.0)
    # Bottom row of the image becomes data row 0.
    np.testing.assert_array_equal(grid.data[0], [0, 0, 0, 100])
    np.testing.assert_array_equal(grid.data[2], [100, 0, 0, 255])
    # The top-left pixel is the cell at the largest y: its centre is origin + (0.25, 1.25).
    assert grid.is_occupied(np.array([1.25, -0.75]))


def test_load_negate(tmp_path: Path) -> None:
    _p2(tmp_path / "m.pgm")
    grid = load_map_server(_yaml(tmp_path / "m.yaml", "m.pgm", negate=1))
    # negate: p = v/255: 0 → free, 254 → occupied, 205 → p = 0.804 > 0.65 → occupied.
    np.testing.assert_array_equal(grid.data[2], [0, 100, 100, 100])


def test_load_binary_pgm_and_png(tmp_path: Path) -> None:
    import matplotlib.image as mpimg

    pixels = np.array(PIXELS, dtype=np.uint8)
    (tmp_path / "b.pgm").write_bytes(b"P5\n4 3\n255\n" + pixels.tobytes())
    a = load_map_server(_yaml(tmp_path / "b.yaml", "b.pgm"))
    mpimg.imsave(tmp_path / "c.png", pixels, cmap="gray", vmin=0, vmax=255)
    b = load_map_server(_yaml(tmp_path / "c.yaml", "c.png"))
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.data[0], [0, 0, 0, 100])


@pytest.mark.parametrize(
    ("over", "match"),
    [
        ({"resolution": None}, "missing keys"),
        ({"free_thresh": 0.7}, "thresholds"),
        ({"occupied_thresh": 1.5}, "thresholds"),
        ({"resolution": -1}, "resolution"),
        ({"origin": "[1, 2]"}, "origin"),
        ({"negate": 2}, "negate"),
        ({"mode": "scale"}, "trinary"),
        ({"extra": 1}, "unknown keys"),
        ({"image": "missing.pgm"}, "cannot read"),
        ({"image": "m.bmp"}, "unsupported"),
    ],
)
def test_load_errors(tmp_path: Path, over: dict[str, object], match: str) -> None:
    _p2(tmp_path / "m.pgm")
    with pytest.raises(ScenarioError, match=match):
        load_map_server(_yaml(tmp_path / "m.yaml", "m.pgm", **over))


def test_load_bad_images(tmp_path: Path) -> None:
    (tmp_path / "t.pgm").write_bytes(b"P5\n4 3\n255\n\x00\x01")
    with pytest.raises(ScenarioError, match="truncated"):
        load_map_server(_yaml(tmp_path / "t.yaml", "t.pgm"))
    (tmp_path / "x.pgm").write_bytes(b"P6\n4 3\n255\n")
    with pytest.raises(ScenarioError, match="PGM"):
        load_map_server(_yaml(tmp_path / "x.yaml", "x.pgm"))
    (tmp_path / "bad.yaml").write_text("image: [unclosed", encoding="utf-8")
    with pytest.raises(ScenarioError, match="YAML"):
        load_map_server(tmp_path / "bad.yaml")
    with pytest.raises(ScenarioError, match="cannot read"):
        load_map_server(tmp_path / "nothing.yaml")


@pytest.mark.parametrize(
    "grid",
    [
        corridor_map(),
        door_map(),
        dead_end_map(),
        thesis_room_map(),
        cluttered_map(np.random.default_rng(7)),
    ],
    ids=["corridor", "door", "dead_end", "thesis_room", "cluttered"],
)
def test_write_map_server_round_trip(tmp_path: Path, grid: OccupancyGrid) -> None:
    write_map_server(grid, tmp_path / "map.yaml")
    back = load_map_server(tmp_path / "map.yaml")
    np.testing.assert_array_equal(back.data, grid.data)
    assert back.resolution == grid.resolution
    assert back.origin == grid.origin


def test_unknown_cells_round_trip(tmp_path: Path) -> None:
    data = np.array([[0, 100], [255, 0]], dtype=np.uint8)
    grid = OccupancyGrid(data, 0.2, (0.5, 0.5, 0.1))
    write_map_server(grid, tmp_path / "u.yaml")
    np.testing.assert_array_equal(load_map_server(tmp_path / "u.yaml").data, data)


def test_thesis_room_has_its_cylinders() -> None:
    grid = thesis_room_map()
    assert grid.is_occupied(np.array([2.0, 2.5]))
    assert not grid.is_occupied(np.array([2.0, 3.0]))
    assert not grid.is_occupied(np.array([1.0, 1.5]))
    assert grid.is_occupied(np.array([0.01, 3.0]))  # wall


def test_numbers_as_yaml_1_2_writes_them(tmp_path: Path) -> None:
    """ROS reads map YAML as YAML 1.2, where ``5e-1`` is a number; PyYAML (YAML 1.1) gives
    the string. Both spellings load the same map; a word, a bool or NaN is refused."""
    _p2(tmp_path / "m.pgm")
    plain = load_map_server(_yaml(tmp_path / "plain.yaml", "m.pgm"))
    text = (tmp_path / "plain.yaml").read_text()
    assert "resolution: 0.5" in text
    exp = tmp_path / "exp.yaml"
    exp.write_text(text.replace("resolution: 0.5", "resolution: 5e-1").replace("[1.0,", "[1e0,"))
    grid = load_map_server(exp)
    assert grid.resolution == plain.resolution
    assert grid.origin == plain.origin
    np.testing.assert_array_equal(grid.data, plain.data)
    for bad in ("resolution: fast", "resolution: true", "resolution: .nan"):
        broken = tmp_path / "bad.yaml"
        broken.write_text(text.replace("resolution: 0.5", bad))
        with pytest.raises(ScenarioError, match="resolution must be"):
            load_map_server(broken)
