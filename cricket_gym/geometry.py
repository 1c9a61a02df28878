"""Plane geometry shared by the 2-D renderer and the recordings (NumPy only)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

__all__ = ["convex_hull"]


def convex_hull(points: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Convex hull of 2-D points (n, 2), counter-clockwise, without collinear points.

    Andrew's monotone chain, written here because scipy is not a dependency of cricket-gym
    (and is not installed in its environment); the point sets are tiny (the 8 corners of a
    box, a dozen contact points), so a pure-Python O(n log n) hull is fast enough. Returns
    the distinct points themselves when there are fewer than 3 of them.
    """
    pts = sorted({(float(x), float(y)) for x, y in points})
    if len(pts) < 3:
        return np.array(pts, dtype=np.float64).reshape(-1, 2)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0.0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0.0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], dtype=np.float64)
