"""VFH+ decision time for a 1,081-beam scan (Hokuyo UTM-30LX: 270° at 0.25°).

Ours (numpy, lookup tables, bincount histogram) against a plain-Python loop written from
the VFH+ definition (cell by cell, sector by sector), on the thesis room: 6 m × 6 m with
the four 0.5 m cylinders of §5.2. Target: < 0.5 ms per decision.
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks._harness import Row, check_target, median_time, print_table
from intelligent_lead.messages import LaserScan, Pose2D
from intelligent_lead.navigation.maps import THESIS_OBSTACLES
from intelligent_lead.navigation.vfh import VFHConfig, VFHPlus


def _room_scan(x: float, y: float, yaw: float, n: int = 1081) -> LaserScan:
    """Analytic ray cast in the 6 m room with the thesis cylinders (radius 0.25 m)."""
    a0, inc = -3 * math.pi / 4, 1.5 * math.pi / (n - 1)
    ang = yaw + a0 + inc * np.arange(n)
    dx, dy = np.cos(ang), np.sin(ang)
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(dx > 0, (6.0 - x) / dx, np.where(dx < 0, -x / dx, np.inf))
        ty = np.where(dy > 0, (6.0 - y) / dy, np.where(dy < 0, -y / dy, np.inf))
    r = np.minimum(tx, ty)
    for cx, cy in THESIS_OBSTACLES:
        ox, oy = x - cx, y - cy
        b = ox * dx + oy * dy
        disc = b * b - (ox * ox + oy * oy - 0.25**2)
        t = -b - np.sqrt(np.maximum(disc, 0.0))
        r = np.where((disc >= 0) & (t > 0), np.minimum(r, t), r)
    return LaserScan(
        t=0.0, angle_min=a0, angle_increment=inc, range_min=0.1, range_max=30.0, ranges=r
    )


def _naive_decide(
    cfg: VFHConfig, grid: np.ndarray, scan: LaserScan, pose: Pose2D, target: float
) -> float | None:
    """Grid update (hits and clearing) and histograms with Python loops (same maths)."""
    w, res, n = cfg.window_cells, cfg.resolution, cfg.sectors
    c0 = w // 2
    cx, cy = math.floor(pose.x / res), math.floor(pose.y / res)
    x0, y0 = (cx - c0) * res, (cy - c0) * res
    hits = set()
    for k, r in enumerate(scan.ranges):
        a = scan.angle_min + k * scan.angle_increment
        if not (cfg.scan_fov[0] <= a <= cfg.scan_fov[1]) or not r < scan.range_max:
            continue
        col = math.floor((pose.x + r * math.cos(pose.yaw + a) - x0) / res)
        row = math.floor((pose.y + r * math.sin(pose.yaw + a) - y0) / res)
        if 0 <= row < w and 0 <= col < w:
            hits.add((row, col))
    for i in range(w):
        for j in range(w):
            if (i, j) in hits:
                grid[i, j] = min(cfg.certainty_max, grid[i, j] + cfg.certainty_increment)
                continue
            # Free-space clearing: the beam toward the cell centre reached beyond it.
            ex = (cx + j - c0 + 0.5) * res - pose.x
            ey = (cy + i - c0 + 0.5) * res - pose.y
            rel = (math.atan2(ey, ex) - pose.yaw - scan.angle_min) % (2 * math.pi)
            k = round(rel / scan.angle_increment)
            if 0 <= k < len(scan.ranges):
                a = scan.angle_min + k * scan.angle_increment
                reach = min(float(scan.ranges[k]), scan.range_max)
                in_fov = cfg.scan_fov[0] <= a <= cfg.scan_fov[1]
                if in_fov and math.hypot(ex, ey) < reach - res:
                    grid[i, j] = max(0.0, grid[i, j] - cfg.certainty_decrement)
    d_max = math.sqrt(2) * c0 * res
    b = (cfg.magnitude_a - 1) / d_max**2
    alpha = 2 * math.pi / n
    h = [0.0] * n
    for i in range(w):
        for j in range(w):
            if grid[i, j] == 0 or (i == c0 and j == c0):
                continue
            dx, dy = (j - c0) * res, (i - c0) * res
            d = math.hypot(dx, dy)
            beta = math.atan2(dy, dx)
            rr = cfg.enlargement_radius
            gamma = math.pi / 2 if d <= rr else math.asin(rr / d)
            m = grid[i, j] ** 2 * (cfg.magnitude_a - b * d * d)
            for s in range(n):
                if abs((s * alpha - beta + math.pi) % (2 * math.pi) - math.pi) <= gamma:
                    h[s] += m
    free = [v < cfg.threshold_low for v in h]
    best = None
    for s in range(n):
        if free[s]:
            g = cfg.mu_target * min(abs(s - target / alpha) % n, n - abs(s - target / alpha) % n)
            if best is None or g < best[0]:
                best = (g, s * alpha)
    return None if best is None else best[1]


def main() -> None:
    cfg = VFHConfig()
    pose = Pose2D(0.0, 1.0, 2.0, math.pi / 2)
    scan = _room_scan(pose.x, pose.y, pose.yaw)
    vfh = VFHPlus(cfg)
    target = math.pi / 2

    def ours() -> object:
        return vfh.decide(scan, pose, (0.0, 0.0, 0.0), target, 0.5)

    grid = np.zeros((cfg.window_cells, cfg.window_cells))

    def naive() -> object:
        return _naive_decide(cfg, grid, scan, pose, target)

    t_ours = median_time(ours, repeat=7, number=200)
    t_grid = median_time(lambda: vfh.update_grid(scan, pose, (0.0, 0.0, 0.0)), repeat=7, number=200)
    t_eval = median_time(lambda: vfh.evaluate(0.0, pose.yaw, target, 0.5), repeat=7, number=200)
    t_naive = median_time(naive, repeat=3, number=1)
    rows = [
        Row(
            "decide(), 1081 beams",
            t_ours * 1e3,
            t_naive * 1e3,
            "ms",
            "naive Python VFH+",
            "same maths, loops; no library peer",
        ),
        Row("  update_grid() only", t_grid * 1e3, None, "ms"),
        Row("  evaluate() only (stages 2-6)", t_eval * 1e3, None, "ms"),
        Row("decisions per second", 1.0 / t_ours, None, "Hz", note="scan rate 40 Hz"),
    ]
    print_table("VFH+ decision time (thesis room, 1,081-beam scan)", rows)
    check_target(
        "VFH+ decision for a 1,081-beam scan < 0.5 ms",
        f"{t_ours * 1e3:.3f} ms",
        t_ours < 0.5e-3,
        measure="decide(), 1081 beams",
    )


if __name__ == "__main__":
    main()
