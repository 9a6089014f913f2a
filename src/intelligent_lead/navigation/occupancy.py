"""Occupancy grids: the value type, world↔cell conversions, inflation and ROS map files.

An :class:`OccupancyGrid` holds ``data[row, col]`` with ``row`` along the grid's y axis and
``col`` along its x axis; cell ``(0, 0)``'s outer corner sits at ``origin = (x, y, yaw)``
in the world frame (README *Conventions*), exactly as ROS ``nav_msgs/OccupancyGrid``.
Cell values are :class:`CellState` codes; anything non-zero is an obstacle to the
simulator (unknown counts as occupied, the conservative choice).

:func:`load_map_server` reads the ROS ``map_server`` format (a YAML file naming a PGM or
PNG image). The image's first row is the map's **top** (largest y), so it is flipped into
``data``'s bottom-up row order. Trinary mode: ``p = (255 − v)/255`` (or ``v/255`` with
``negate``), occupied when ``p > occupied_thresh``, free when ``p < free_thresh``,
unknown otherwise (ROS ``map_server`` ``image_loader.cpp``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path

import numpy as np
import yaml
from numpy.typing import ArrayLike, NDArray
from scipy import ndimage

from intelligent_lead.errors import InvalidInputError, ScenarioError
from intelligent_lead.input_files import refuse_special_file

__all__ = [
    "CellState",
    "OccupancyGrid",
    "inflate",
    "inflate_footprint",
    "load_map_server",
    "obstacle_outline",
    "read_pgm",
]

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


class CellState(IntEnum):
    """Codes stored in :attr:`OccupancyGrid.data` (uint8)."""

    FREE = 0
    OCCUPIED = 100
    UNKNOWN = 255


@dataclass(frozen=True, slots=True, eq=False)
class OccupancyGrid:
    """A 2-D occupancy grid in the world frame.

    Attributes:
        data: uint8 :class:`CellState` codes, shape (rows, cols), indexed [row = y, col = x];
            read-only.
        resolution: cell edge length, m.
        origin: (x, y, yaw) of cell (0, 0)'s outer corner in the world frame, m and rad.
    """

    data: NDArray[np.uint8]
    resolution: float
    origin: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        arr = np.asarray(self.data)
        if arr.ndim != 2 or arr.size == 0:
            raise InvalidInputError(f"grid data must be a non-empty 2-D array, got {arr.shape}")
        if arr.dtype == np.bool_:
            arr = np.where(arr, CellState.OCCUPIED, CellState.FREE)
        codes = np.asarray(arr).astype(np.uint8)
        if not np.all(np.isin(codes, [int(c) for c in CellState])):
            raise InvalidInputError("grid data must hold CellState codes (0, 100, 255) or bools")
        codes.flags.writeable = False
        object.__setattr__(self, "data", codes)
        res = float(self.resolution)
        if not (math.isfinite(res) and res > 0):
            raise InvalidInputError(f"resolution must be positive, got {self.resolution}")
        object.__setattr__(self, "resolution", res)
        origin = tuple(float(v) for v in self.origin)
        if len(origin) != 3 or not all(math.isfinite(v) for v in origin):
            raise InvalidInputError(f"origin must be three finite numbers, got {self.origin}")
        object.__setattr__(self, "origin", origin)

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, cols)."""
        return (int(self.data.shape[0]), int(self.data.shape[1]))

    @property
    def occupied(self) -> NDArray[np.bool_]:
        """True where a cell is an obstacle (occupied or unknown)."""
        out: NDArray[np.bool_] = np.asarray(self.data != CellState.FREE, dtype=bool)
        return out

    @property
    def width(self) -> float:
        """Extent along the grid's x axis, m."""
        return self.shape[1] * self.resolution

    @property
    def height(self) -> float:
        """Extent along the grid's y axis, m."""
        return self.shape[0] * self.resolution

    def world_to_cell(self, points: ArrayLike) -> IntArray:
        """World points (..., 2) in m → integer (row, col) (..., 2); may lie outside."""
        p = np.asarray(points, dtype=np.float64)
        if p.shape[-1:] != (2,):
            raise InvalidInputError(f"points must have shape (..., 2), got {p.shape}")
        ox, oy, yaw = self.origin
        dx, dy = p[..., 0] - ox, p[..., 1] - oy
        c, s = math.cos(yaw), math.sin(yaw)
        gx = c * dx + s * dy
        gy = -s * dx + c * dy
        col = np.floor(gx / self.resolution).astype(np.int64)
        row = np.floor(gy / self.resolution).astype(np.int64)
        out: IntArray = np.stack([row, col], axis=-1)
        return out

    def cell_to_world(self, cells: ArrayLike) -> FloatArray:
        """Integer (row, col) (..., 2) → world position (..., 2) of the cell centres, m."""
        rc = np.asarray(cells, dtype=np.float64)
        if rc.shape[-1:] != (2,):
            raise InvalidInputError(f"cells must have shape (..., 2), got {rc.shape}")
        gx = (rc[..., 1] + 0.5) * self.resolution
        gy = (rc[..., 0] + 0.5) * self.resolution
        ox, oy, yaw = self.origin
        c, s = math.cos(yaw), math.sin(yaw)
        out: FloatArray = np.stack([ox + c * gx - s * gy, oy + s * gx + c * gy], axis=-1)
        return out

    def contains(self, cells: ArrayLike) -> NDArray[np.bool_]:
        """True for (row, col) indices inside the grid."""
        rc = np.asarray(cells)
        rows, cols = self.shape
        inside: NDArray[np.bool_] = (
            (rc[..., 0] >= 0) & (rc[..., 0] < rows) & (rc[..., 1] >= 0) & (rc[..., 1] < cols)
        )
        return inside

    def is_occupied(self, points: ArrayLike) -> NDArray[np.bool_]:
        """True where world points (..., 2) fall on an obstacle cell or outside the grid."""
        rc = self.world_to_cell(points)
        inside = self.contains(rc)
        rows, cols = self.shape
        r = np.clip(rc[..., 0], 0, rows - 1)
        c = np.clip(rc[..., 1], 0, cols - 1)
        out: NDArray[np.bool_] = ~inside | self.occupied[r, c]
        return out

    def with_data(self, data: ArrayLike) -> OccupancyGrid:
        """Same geometry, new cells."""
        return OccupancyGrid(np.asarray(data), self.resolution, self.origin)


def inflate(grid: OccupancyGrid, radius: float) -> OccupancyGrid:
    """Grow obstacles by ``radius`` (m): a free cell whose centre lies within ``radius`` of an
    obstacle cell's centre becomes occupied (Euclidean distance transform).

    Unknown cells are obstacles and are kept as unknown; new obstacle cells are OCCUPIED.
    """
    if not (math.isfinite(radius) and radius >= 0):
        raise InvalidInputError(f"inflation radius must be non-negative, got {radius}")
    occ = grid.occupied
    if radius == 0 or not occ.any():
        return grid
    dist = ndimage.distance_transform_edt(~occ) * grid.resolution
    grown = (dist <= radius + 1e-9) & ~occ
    data = grid.data.copy()
    data[grown] = CellState.OCCUPIED
    return grid.with_data(data)


def inflate_footprint(grid: OccupancyGrid, radius: float) -> OccupancyGrid:
    """Block every free cell where a disc of ``radius`` (m) centred on the cell centre
    would overlap an obstacle cell.

    An obstacle cell is a square, not a point: the clearance of a cell centre is its
    distance to the nearest obstacle cell's centre less half a cell (the clearance the
    simulator scores a robot by). A cell is blocked when that clearance is below
    ``radius``; a disc that exactly touches an obstacle is not blocked. :func:`inflate`
    measures centre to centre, so a cell it leaves free can hold a disc that reaches
    ``resolution / 2`` into an obstacle cell.
    """
    if not (math.isfinite(radius) and radius >= 0):
        raise InvalidInputError(f"footprint radius must be non-negative, got {radius}")
    occ = grid.occupied
    if not occ.any():
        return grid
    res = grid.resolution
    clearance = ndimage.distance_transform_edt(~occ) * res - 0.5 * res
    grown = (clearance < radius - 1e-9) & ~occ
    data = grid.data.copy()
    data[grown] = CellState.OCCUPIED
    return grid.with_data(data)


def obstacle_outline(grid: OccupancyGrid, spacing: float = 0.01) -> FloatArray:
    """Points (N×2, world, m) on every edge of an obstacle cell that faces a free cell,
    ``spacing`` m apart at most, corners included: the obstacles' outline as a scanner
    without noise would see it (cells beyond the grid count as obstacles)."""
    if not (math.isfinite(spacing) and spacing > 0):
        raise InvalidInputError(f"outline spacing must be positive, got {spacing}")
    occ = grid.occupied
    padded = np.pad(occ, 1, constant_values=True)
    res = grid.resolution
    n = max(2, math.ceil(res / spacing) + 1)
    along = np.linspace(-0.5, 0.5, n)
    parts = []
    # (neighbour slice of the padded grid, edge offset across, edge along x?) per side
    sides = (
        (padded[1:-1, 2:], (0.5, 0.0)),  # east neighbour: edge at +x
        (padded[1:-1, :-2], (-0.5, 0.0)),  # west
        (padded[2:, 1:-1], (0.0, 0.5)),  # north (row + 1 = +y)
        (padded[:-2, 1:-1], (0.0, -0.5)),  # south
    )
    for neighbour, (ox, oy) in sides:
        rc = np.argwhere(occ & ~neighbour).astype(np.float64)
        if rc.size == 0:
            continue
        # cell-frame offsets (x = col, y = row) of the samples on this edge
        ex = np.full(n, ox) if ox else along
        ey = np.full(n, oy) if oy else along
        cols = rc[:, 1:2] + ex[None, :]
        rows = rc[:, 0:1] + ey[None, :]
        parts.append(np.stack([rows.ravel(), cols.ravel()], axis=-1))
    if not parts:
        return np.zeros((0, 2))
    cells = np.concatenate(parts)
    return grid.cell_to_world(cells)


def read_pgm(path: Path) -> NDArray[np.uint8]:
    """Read a binary (P5) or ASCII (P2) PGM image as uint8 grey levels (rows top first).

    16-bit images (maxval > 255) are scaled to 0..255.
    """
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ScenarioError(f"cannot read map image {path}: {exc}") from exc
    tokens: list[bytes] = []
    pos = 0
    # Header: magic, width, height, maxval; '#' starts a comment up to end of line.
    while len(tokens) < 4 and pos < len(raw):
        ch = raw[pos : pos + 1]
        if ch == b"#":
            end = raw.find(b"\n", pos)
            pos = len(raw) if end < 0 else end + 1
        elif ch.isspace():
            pos += 1
        else:
            start = pos
            while pos < len(raw) and not raw[pos : pos + 1].isspace() and raw[pos] != ord("#"):
                pos += 1
            tokens.append(raw[start:pos])
    if len(tokens) < 4 or tokens[0] not in (b"P2", b"P5"):
        raise ScenarioError(f"{path} is not a P2/P5 PGM image")
    try:
        width, height, maxval = int(tokens[1]), int(tokens[2]), int(tokens[3])
    except ValueError as exc:
        raise ScenarioError(f"{path}: bad PGM header {tokens!r}") from exc
    if width * height > MAX_MAP_CELLS:
        raise ScenarioError(f"{path} is {width} × {height} pixels; at most {MAX_MAP_CELLS} cells")
    if width <= 0 or height <= 0 or not 0 < maxval < 65536:
        raise ScenarioError(f"{path}: bad PGM size {width}x{height} maxval {maxval}")
    count = width * height
    if tokens[0] == b"P5":
        body = raw[pos + 1 :]
        dtype = np.dtype(np.uint8) if maxval < 256 else np.dtype(">u2")
        if len(body) < count * dtype.itemsize:
            raise ScenarioError(f"{path}: PGM data truncated")
        values = np.frombuffer(body, dtype=dtype, count=count).astype(np.float64)
    else:
        words = raw[pos:].split()
        if len(words) < count:
            raise ScenarioError(f"{path}: PGM data truncated")
        # Grey levels are decimal integers: "nan", "-5" or "1e3" are not pixels.
        bad = next((w for w in words[:count] if not w.isdigit()), None)
        if bad is not None:
            shown = bad[:20].decode("latin-1")
            raise ScenarioError(f"{path}: bad P2 PGM value {shown!r} (decimal 0..{maxval})")
        values = np.array(words[:count], dtype=np.float64)
    if np.any(values > maxval):
        raise ScenarioError(f"{path}: PGM value above maxval {maxval}")
    grey = np.round(values * (255.0 / maxval)).astype(np.uint8)
    return grey.reshape(height, width)


MAX_MAP_CELLS = 25_000_000
"""Most cells of a map image (5000 × 5000: a 250 m square at 5 cm); a larger image,
such as a few-kB PNG that inflates to gigabytes, is refused before it is decoded."""


MAX_ORIGIN_M = 1.0e7
"""Largest |x|, |y| of a map origin, m (beyond the Earth's radius it is not a place)."""
MIN_RESOLUTION_M = 1.0e-4
"""Finest map cell, m (0.1 mm)."""
MAX_RESOLUTION_M = 1.0e3
"""Coarsest map cell, m (1 km)."""


def _check_image_size(path: Path) -> None:
    """Refuse an image whose declared size exceeds :data:`MAX_MAP_CELLS`, undecoded."""
    refuse_special_file(path, "map image", ScenarioError)
    try:
        with path.open("rb") as fh:
            head = fh.read(24)
        size = path.stat().st_size
    except OSError as exc:
        raise ScenarioError(f"cannot read map image {path}: {exc.strerror or exc}") from exc
    if size > 4 * MAX_MAP_CELLS:
        raise ScenarioError(f"map image {path} is {size} bytes; at most {4 * MAX_MAP_CELLS}")
    if head[:8] == b"\x89PNG\r\n\x1a\n" and len(head) >= 24:
        width, height = int.from_bytes(head[16:20], "big"), int.from_bytes(head[20:24], "big")
        if width * height > MAX_MAP_CELLS:
            raise ScenarioError(
                f"map image {path} is {width} × {height} pixels; at most {MAX_MAP_CELLS} cells"
            )


def _read_image(path: Path) -> NDArray[np.uint8]:
    """Grey levels 0..255, rows top first; colour images averaged like map_server."""
    suffix = path.suffix.lower()
    if suffix not in (".pgm", ".png"):
        raise ScenarioError(f"map image {path}: unsupported type {path.suffix!r} (PGM or PNG)")
    _check_image_size(path)
    if suffix == ".pgm":
        return read_pgm(path)
    import matplotlib.image as mpimg

    try:
        img = np.asarray(mpimg.imread(str(path)), dtype=np.float64)
    except (OSError, ValueError, SyntaxError) as exc:
        raise ScenarioError(f"cannot read map image {path}: {exc}") from exc
    if img.ndim == 3:
        # map_server averages the colour channels and ignores alpha.
        img = img[..., :3].mean(axis=2) if img.shape[2] >= 3 else img[..., 0]
    if img.ndim != 2 or img.size == 0:
        raise ScenarioError(f"{path}: unexpected image shape {img.shape}")
    # matplotlib gives PNG data as floats in [0, 1].
    grey: NDArray[np.uint8] = np.round(np.clip(img, 0.0, 1.0) * 255.0).astype(np.uint8)
    return grey


_YAML12_FLOAT = re.compile(r"[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?")
"""A number as YAML 1.2 (ROS's yaml-cpp) reads it; PyYAML's YAML 1.1 leaves ``5e-2`` (no dot)
a string."""


def _as_number(value: object) -> float | None:
    """``value`` as a float when YAML 1.2 reads it as a number, else None."""
    if isinstance(value, bool):
        return None
    if isinstance(value, int | float):
        return float(value)
    if isinstance(value, str) and _YAML12_FLOAT.fullmatch(value.strip()):
        return float(value)
    return None


def _number(meta: dict[str, object], key: str, path: Path) -> float:
    value = meta[key]
    out = _as_number(value)
    if out is None:
        raise ScenarioError(f"{path}: {key} must be a number, got {value!r}")
    if not math.isfinite(out):
        raise ScenarioError(f"{path}: {key} must be finite, got {value!r}")
    return out


def load_map_server(yaml_path: str | Path) -> OccupancyGrid:
    """Load a ROS ``map_server`` map (YAML + PGM/PNG) as an :class:`OccupancyGrid`.

    Keys: ``image`` (relative to the YAML file), ``resolution`` (m/cell), ``origin``
    ``[x, y, yaw]`` (m, rad: the lower-left pixel's corner in the world), ``occupied_thresh``,
    ``free_thresh`` (0 ≤ free < occupied ≤ 1), ``negate`` (0/1), optional ``mode``
    (``trinary``, the default, or ``scale``/``raw`` which this loader refuses).

    Raises:
        ScenarioError: missing or invalid keys, bad thresholds, unreadable image.
    """
    path = Path(yaml_path)
    refuse_special_file(path, "map file", ScenarioError)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"cannot read map file {path}: {exc}") from exc
    try:
        meta = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: invalid YAML: {exc}") from exc
    if not isinstance(meta, dict):
        raise ScenarioError(f"{path}: expected a YAML mapping")
    required = ("image", "resolution", "origin", "occupied_thresh", "free_thresh", "negate")
    missing = [k for k in required if k not in meta]
    if missing:
        raise ScenarioError(f"{path}: missing keys {missing}")
    known = {*required, "mode"}
    unknown = sorted(set(meta) - known)
    if unknown:
        raise ScenarioError(f"{path}: unknown keys {unknown}")
    mode = meta.get("mode", "trinary")
    if mode != "trinary":
        raise ScenarioError(f"{path}: only mode 'trinary' is supported, got {mode!r}")
    resolution = _number(meta, "resolution", path)
    if not MIN_RESOLUTION_M <= resolution <= MAX_RESOLUTION_M:
        raise ScenarioError(
            f"{path}: resolution must be in [{MIN_RESOLUTION_M:g}, {MAX_RESOLUTION_M:g}] "
            f"m/cell, got {resolution}"
        )
    occupied_thresh = _number(meta, "occupied_thresh", path)
    free_thresh = _number(meta, "free_thresh", path)
    if not 0.0 <= free_thresh < occupied_thresh <= 1.0:
        raise ScenarioError(
            f"{path}: thresholds must satisfy 0 <= free_thresh < occupied_thresh <= 1, "
            f"got free {free_thresh}, occupied {occupied_thresh}"
        )
    origin = meta["origin"]
    if not isinstance(origin, list) or len(origin) != 3:
        raise ScenarioError(f"{path}: origin must be [x, y, yaw], got {origin!r}")
    numbers = [_as_number(v) for v in origin]
    if any(v is None for v in numbers):
        raise ScenarioError(f"{path}: origin must be numbers, got {origin!r}")
    ox, oy, oyaw = (float(v) for v in numbers if v is not None)
    if not all(math.isfinite(v) for v in (ox, oy, oyaw)):
        raise ScenarioError(f"{path}: origin must be finite, got {origin!r}")
    if max(abs(ox), abs(oy)) > MAX_ORIGIN_M or abs(oyaw) > 4 * math.pi:
        raise ScenarioError(
            f"{path}: origin {origin!r} is beyond ±{MAX_ORIGIN_M:g} m or its yaw beyond ±4π rad"
        )
    negate = meta["negate"]
    if negate not in (0, 1) or isinstance(negate, float):
        raise ScenarioError(f"{path}: negate must be 0 or 1, got {negate!r}")
    image = meta["image"]
    if not isinstance(image, str) or not image:
        raise ScenarioError(f"{path}: image must be a file name, got {image!r}")
    image_path = Path(image) if Path(image).is_absolute() else path.parent / image
    grey = _read_image(image_path).astype(np.float64)
    p = grey / 255.0 if negate else (255.0 - grey) / 255.0
    data = np.full(grey.shape, CellState.UNKNOWN, dtype=np.uint8)
    data[p > occupied_thresh] = CellState.OCCUPIED
    data[p < free_thresh] = CellState.FREE
    # The image's first row is the map's top (largest y); data rows go bottom-up.
    return OccupancyGrid(data[::-1].copy(), resolution, (ox, oy, oyaw))
