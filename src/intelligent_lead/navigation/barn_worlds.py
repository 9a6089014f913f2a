"""BARN-like navigation worlds: cellular-automaton cylinder fields, as the benchmark builds them.

The Benchmark for Autonomous Robot Navigation (D. Perille, A. Truong, X. Xiao, P. Stone,
"Benchmarking Metric Ground Navigation", IEEE SSRR 2020) places cylinders of radius
0.075 m on a 0.15 m lattice. Its obstacle field comes from a cellular automaton, which
this module reproduces:

1. **Random fill.** A grid of ``rows`` (across the field) × ``cols`` (along the way) lattice
   cells; the first and last row are walls, every other cell is filled with probability
   ``fill``.
2. **Smoothing**, ``smooth_iter`` times, all cells at once: a cell with more than 4 filled
   neighbours (of 8; beyond the first and last row counts as filled, beyond the ends of
   the way as free) is filled, one with fewer than 2 is emptied, others keep their state.
   Low fills smooth into scattered posts, high fills into walls and pockets.
3. **A passage.** BARN's generator (``JackalMap``) marks the ``kernel`` × ``kernel``
   windows of free lattice cells (4 × 4: 0.6 m, the Jackal's navigable space) and, when
   no chain of them joins the start end to the goal end, clears a kernel-wide corridor
   between the two largest regions. Here: the cheapest 4-connected chain of windows from
   the start end to the goal end (each filled cell it must clear costs one) is cleared —
   the same guarantee (a kernel-wide way through) with the fewest cylinders removed.

**Layout** (the shared development worlds' geometry): a 6.5 m × 15 m map of 0.05 m cells,
origin (−5.5, −1); a wall of cylinders at y = 0.075 m behind the start and along both
sides (x = −0.075 and −4.425 m) up to the field's end; the field's 30 × 30 lattice cells
(30 × 0.15 m = 4.5 m wide, rows 0 and 29 being the side walls) from y = 5.175 to
9.525 m; start (−2.25, 3.0) facing +y, goal (−2.25, 13.0) — 10 m ahead, in open floor.
Each cylinder is rasterised as the 3 × 3 cells of its lattice cell (as the development
maps are: adjacent cylinders form a solid wall).

**Difficulty.** :func:`difficulty_band` sorts a world by the fraction of its field's
inner lattice cells that hold a cylinder (``field_fill``): ``easy`` below 0.10,
``medium`` below 0.16, ``hard`` from there on (the seven development worlds span
0.05–0.19).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.navigation.occupancy import CellState, OccupancyGrid

__all__ = [
    "BarnWorld",
    "BarnWorldSpec",
    "DifficultyBand",
    "barn_world",
    "cellular_field",
    "clear_passage",
    "difficulty_band",
    "world_family",
]

BoolArray = NDArray[np.bool_]

LATTICE = 0.15
"""Cylinder lattice spacing, m."""
CYLINDER_RADIUS = 0.075
"""m."""
_RES = 0.05
_CELLS = 3  # map cells per lattice cell
_ORIGIN = (-5.5, -1.0)
_SHAPE = (300, 130)  # map rows (y), cols (x)
_FIELD_ROWS = 30  # across x (0 and 29: side walls)
_FIELD_COLS = 30  # along y
_WALL_X0 = -0.075  # lattice row 0; row r at x = −0.075 − 0.15 r
_FIELD_Y0 = 5.175  # lattice column 0 of the field
_START = (-2.25, 3.0, math.pi / 2)
_GOAL = (-2.25, 13.0)


class DifficultyBand(Enum):
    """Difficulty by the field's fill (module docstring)."""

    EASY = "easy"
    MEDIUM = "medium"
    HARD = "hard"


@dataclass(frozen=True, slots=True)
class BarnWorldSpec:
    """How to build one world.

    Attributes:
        seed: random seed of the fill.
        fill: initial fill probability of the inner cells.
        smooth_iter: smoothing iterations.
        kernel: passage width in lattice cells (BARN's kernel of 4 × 0.15 m = 0.6 m, the
            Jackal's navigable window).
    """

    seed: int
    fill: float
    smooth_iter: int
    kernel: int = 4

    def __post_init__(self) -> None:
        if not (0.0 <= self.fill < 1.0):
            raise ConfigurationError(f"fill must be in [0, 1), got {self.fill}")
        if self.smooth_iter < 0:
            raise ConfigurationError(f"smooth_iter must be ≥ 0, got {self.smooth_iter}")
        if not 1 <= self.kernel <= _FIELD_ROWS - 2:
            raise ConfigurationError(f"kernel must be in [1, {_FIELD_ROWS - 2}]")


@dataclass(frozen=True, slots=True, eq=False)
class BarnWorld:
    """A built world.

    Attributes:
        spec: how it was built.
        field: the lattice field, True = cylinder, [row across x, column along y].
        grid: the occupancy map (0.05 m cells).
        start: (x, y, yaw), m and rad.
        goal: (x, y), m.
        cylinders: (x, y) of every cylinder centre, m (walls included).
    """

    spec: BarnWorldSpec
    field: BoolArray
    grid: OccupancyGrid
    start: tuple[float, float, float]
    goal: tuple[float, float]
    cylinders: tuple[tuple[float, float], ...]

    @property
    def field_fill(self) -> float:
        """Fraction of the inner lattice cells (side walls excluded) holding a cylinder."""
        return float(self.field[1:-1].mean())

    @property
    def band(self) -> DifficultyBand:
        """The difficulty band."""
        return difficulty_band(self.field_fill)


def difficulty_band(field_fill: float) -> DifficultyBand:
    """``easy`` below 0.10, ``medium`` below 0.16, else ``hard``."""
    if field_fill < 0.10:
        return DifficultyBand.EASY
    if field_fill < 0.16:
        return DifficultyBand.MEDIUM
    return DifficultyBand.HARD


def cellular_field(
    rng: np.random.Generator, fill: float, smooth_iter: int, shape: tuple[int, int] | None = None
) -> BoolArray:
    """Steps 1–2 of the module docstring: random fill, then BARN's smoothing rule."""
    rows, cols = shape if shape is not None else (_FIELD_ROWS, _FIELD_COLS)
    field = rng.random((rows, cols)) < fill
    field[0, :] = True
    field[-1, :] = True
    for _ in range(smooth_iter):
        # beyond the side walls counts as filled, beyond the ends of the way as free
        padded = np.zeros((rows + 2, cols + 2), dtype=np.int64)
        padded[0, :] = 1
        padded[-1, :] = 1
        padded[1:-1, 1:-1] = field
        neighbours = sum(
            padded[1 + dr : 1 + dr + rows, 1 + dc : 1 + dc + cols]
            for dr in (-1, 0, 1)
            for dc in (-1, 0, 1)
            if dr or dc
        )
        field = np.where(neighbours > 4, True, np.where(neighbours < 2, False, field))
    return field


def clear_passage(field: BoolArray, kernel: int) -> BoolArray:
    """Step 3: the field with the fewest cells cleared so that ``kernel`` × ``kernel`` free
    blocks join the start end (column 0) to the goal end (last column), 4-connected."""
    rows, cols = field.shape
    out = field.copy()
    top = rows - kernel  # block row r covers rows r .. r+kernel-1, inside the side walls
    if top < 1:
        raise ConfigurationError("kernel does not fit between the side walls")
    # blocks: rows 1..top-1 (never the wall rows), columns 0..cols-kernel
    brows = range(1, top)
    bcols = cols - kernel + 1
    cost = {
        (r, c): int(out[r : r + kernel, c : c + kernel].sum()) for r in brows for c in range(bcols)
    }
    heap = [(cost[(r, 0)], (r, 0)) for r in brows]
    heapq.heapify(heap)
    best = {node: g for g, node in heap}
    parent: dict[tuple[int, int], tuple[int, int]] = {}
    end: tuple[int, int] | None = None
    while heap:
        g, node = heapq.heappop(heap)
        if g > best.get(node, math.inf):
            continue
        if node[1] == bcols - 1:
            end = node
            break
        r, c = node
        for nr, nc in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
            if (nr, nc) in cost:
                ng = g + cost[(nr, nc)]
                if ng < best.get((nr, nc), math.inf):
                    best[(nr, nc)] = ng
                    parent[(nr, nc)] = node
                    heapq.heappush(heap, (ng, (nr, nc)))
    assert end is not None  # every block is reachable at some cost
    if best[end] == 0:
        return out
    cell: tuple[int, int] | None = end
    while cell is not None:
        r, c = cell
        out[r : r + kernel, c : c + kernel] = False
        cell = parent.get(cell)
    return out


def _rasterise(field: BoolArray) -> tuple[OccupancyGrid, tuple[tuple[float, float], ...]]:
    occ = np.zeros(_SHAPE, dtype=bool)
    centres: list[tuple[float, float]] = []

    def put(x: float, y: float) -> None:
        # the 3 × 3 map cells of the lattice cell centred on (x, y)
        c0 = round((x - LATTICE / 2 - _ORIGIN[0]) / _RES)
        r0 = round((y - LATTICE / 2 - _ORIGIN[1]) / _RES)
        occ[r0 : r0 + _CELLS, c0 : c0 + _CELLS] = True
        centres.append((x, y))

    rows, cols = field.shape
    n_side = round((_FIELD_Y0 - LATTICE / 2) / LATTICE) + cols  # side wall from y = 0.075
    for k in range(n_side):
        y = LATTICE / 2 + LATTICE * k
        put(_WALL_X0, y)
        put(_WALL_X0 - LATTICE * (rows - 1), y)
    for r in range(1, rows - 1):
        put(_WALL_X0 - LATTICE * r, LATTICE / 2)  # the wall behind the start
    for r in range(1, rows - 1):
        for c in range(cols):
            if field[r, c]:
                put(_WALL_X0 - LATTICE * r, _FIELD_Y0 + LATTICE * c)
    data = np.where(occ, CellState.OCCUPIED, CellState.FREE).astype(np.uint8)
    grid = OccupancyGrid(data=data, resolution=_RES, origin=(*_ORIGIN, 0.0))
    return grid, tuple(centres)


def barn_world(spec: BarnWorldSpec) -> BarnWorld:
    """Build the world of ``spec`` (module docstring)."""
    rng = np.random.default_rng(spec.seed)
    field = clear_passage(cellular_field(rng, spec.fill, spec.smooth_iter), spec.kernel)
    grid, cylinders = _rasterise(field)
    return BarnWorld(spec, field, grid, _START, _GOAL, cylinders)


def world_family(count: int, seed: int = 0) -> tuple[BarnWorldSpec, ...]:
    """``count`` specs spanning the difficulty range: fills evenly from 0.10 to 0.35 and
    smoothing 2–4 iterations in turn, each with its own seed drawn from ``seed``."""
    if count < 1:
        raise ConfigurationError(f"count must be ≥ 1, got {count}")
    seeds = np.random.SeedSequence(seed).generate_state(count)
    fills = np.linspace(0.10, 0.35, count)
    return tuple(
        BarnWorldSpec(seed=int(s), fill=round(float(f), 4), smooth_iter=2 + i % 3)
        for i, (s, f) in enumerate(zip(seeds, fills, strict=True))
    )
