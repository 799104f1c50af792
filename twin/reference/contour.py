"""Contouring errors of a two-axis path: radial deviation from a circle and distance to a reference path.

The tracking error of each axis (``x_r - x``) also counts the lag along the path; what a machined
part shows is the contour error, the distance of the actual tool point from the path, whatever the
time. For a circle (ISO 230-4) it is the radial deviation ``|p - c| - R``; the circular deviation is
the range max - min of the radius over the test.
"""

from __future__ import annotations

import numpy as np


def radial_error_m(points_m: np.ndarray, centre_m: tuple[float, float], radius_m: float) -> np.ndarray:
    """Signed radial deviation ``|p - c| - R`` [m] of points (n, 2) [m]: positive outside the circle."""
    p = np.asarray(points_m, dtype=float)
    return np.hypot(p[:, 0] - centre_m[0], p[:, 1] - centre_m[1]) - radius_m


def path_distance_m(path_m: np.ndarray, points_m: np.ndarray) -> np.ndarray:
    """Distance [m] of each point (n, 2) to the polyline ``path_m`` (m, 2), both in metres.

    The nearest vertex is found with a k-d tree and the point projected on the two segments that
    meet there (repeated vertices, where the path dwells, are dropped first). The polyline's own
    chord error (``h^2 / (8 r)`` for vertices ``h`` apart on a curve of radius ``r``) bounds the
    accuracy: sample the path densely (1 um apart: below 0.01 nm on 25 mm).
    """
    path = np.asarray(path_m, dtype=float)
    path = path[np.r_[True, np.any(np.diff(path, axis=0) != 0.0, axis=1)]]   # a repeated vertex (a dwell)
    pts = np.asarray(points_m, dtype=float)
    from scipy.spatial import cKDTree  # only the reproduction measures it (scipy: 0.3 s to import)
    _, k = cKDTree(path).query(pts)
    best = np.linalg.norm(pts - path[k], axis=1)
    for a_idx, b_idx in ((k - 1, k), (k, k + 1)):
        ok = (a_idx >= 0) & (b_idx < len(path))
        a, b = path[np.clip(a_idx, 0, len(path) - 1)], path[np.clip(b_idx, 0, len(path) - 1)]
        ab = b - a
        length2 = np.einsum("ij,ij->i", ab, ab)
        u = np.clip(np.einsum("ij,ij->i", pts - a, ab) / np.where(length2 > 0.0, length2, 1.0), 0.0, 1.0)
        d = np.linalg.norm(pts - (a + u[:, None] * ab), axis=1)
        best = np.where(ok, np.minimum(best, d), best)
    return best


def first_order_contour_error_m(error_m: np.ndarray, velocity_m_s: np.ndarray) -> np.ndarray:
    """Signed distance of the tool from the reference path [m], to first order, per sample: the
    tracking error vector ``e = x_r - x`` (n, 2) [m] projected on the normal of the reference
    velocity (n, 2) [m/s], ``(e_1*v_2 - e_2*v_1)/|v|`` (left of the motion positive); where the
    reference is (nearly) at rest, ``|e|``. Cheap enough for every period of a recording;
    :func:`path_distance_m` is the exact distance."""
    e1, e2 = error_m[:, 0], error_m[:, 1]
    v1, v2 = velocity_m_s[:, 0], velocity_m_s[:, 1]
    speed = np.hypot(v1, v2)
    moving = speed > 1e-6
    normal = np.divide(e1 * v2 - e2 * v1, speed, out=np.zeros_like(speed), where=moving)
    return np.where(moving, normal, np.hypot(e1, e2))
