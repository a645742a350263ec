"""Detour's findNearestPoly and Habitat's isNavigable for one point at a time, in plain Python
floats, written line by line from DetourNavMeshQuery.cpp, DetourNavMesh.cpp and
DetourCommon.cpp: every polygon in the 2 x 4 x 2 m query box is a candidate (no pruning, no
bucketing), the oracle of the vectorised version in cmn_taichi.scene.navmesh."""

from __future__ import annotations

import math

HALF_EXTENTS = (2.0, 4.0, 2.0)


def _point_in_polygon(pt, verts) -> bool:  # dtPointInPolygon
    c = False
    j = len(verts) - 1
    for i in range(len(verts)):
        vi, vj = verts[i], verts[j]
        if ((vi[2] > pt[2]) != (vj[2] > pt[2])) and (
            pt[0] < (vj[0] - vi[0]) * (pt[2] - vi[2]) / (vj[2] - vi[2]) + vi[0]
        ):
            c = not c
        j = i
    return c


def _closest_height(p, a, b, c):  # dtClosestHeightPointTriangle
    v0 = [c[i] - a[i] for i in range(3)]
    v1 = [b[i] - a[i] for i in range(3)]
    v2 = [p[i] - a[i] for i in range(3)]
    denom = v0[0] * v1[2] - v0[2] * v1[0]
    if abs(denom) < 1e-6:
        return None
    u = v1[2] * v2[0] - v1[0] * v2[2]
    v = v0[0] * v2[2] - v0[2] * v2[0]
    if denom < 0:
        denom, u, v = -denom, -u, -v
    if u >= 0.0 and v >= 0.0 and (u + v) <= denom:
        return a[1] + (v0[1] * u + v1[1] * v) / denom
    return None


def _seg_2d(pt, p, q):  # dtDistancePtSegSqr2D
    pqx, pqz = q[0] - p[0], q[2] - p[2]
    dx, dz = pt[0] - p[0], pt[2] - p[2]
    d = pqx * pqx + pqz * pqz
    t = pqx * dx + pqz * dz
    if d > 0:
        t /= d
    t = min(max(t, 0.0), 1.0)
    dx, dz = p[0] + t * pqx - pt[0], p[2] + t * pqz - pt[2]
    return dx * dx + dz * dz, t


def _closest_on_edges(polygon, pos, only_boundary: bool):  # closestPointOnDetailEdges
    dmin, best = math.inf, None
    for (a, b), boundary in zip(polygon.edges.tolist(), polygon.boundary.tolist(), strict=True):
        if only_boundary and not boundary:
            continue
        d, t = _seg_2d(pos, a, b)
        if d < dmin:
            dmin, best = d, [a[i] + (b[i] - a[i]) * t for i in range(3)]
    return best


def _closest_point_on_poly(polygon, pos):  # dtNavMesh::closestPointOnPoly
    corners = polygon.corners.tolist()
    if _point_in_polygon(pos, corners):
        for a, b, c in polygon.triangles.tolist():
            h = _closest_height(pos, a, b, c)
            if h is not None:
                return [pos[0], h, pos[2]], True
        return [pos[0], _closest_on_edges(polygon, pos, False)[1], pos[2]], True
    return _closest_on_edges(polygon, pos, True), False


def is_navigable(navmesh, point, max_y_delta: float = 0.5) -> bool:
    """One point: the nearest polygon among those whose bounds meet the query box."""
    pos = [float(v) for v in point]
    lo = [pos[i] - HALF_EXTENTS[i] for i in range(3)]
    hi = [pos[i] + HALF_EXTENTS[i] for i in range(3)]
    nearest_d, nearest = math.inf, None
    for polygon in navmesh.polygons:
        low, high = polygon.lower.tolist(), polygon.upper.tolist()
        if any(low[i] > hi[i] or high[i] < lo[i] for i in range(3)):
            continue
        closest, over = _closest_point_on_poly(polygon, pos)
        diff = [pos[i] - closest[i] for i in range(3)]
        if over:
            d = abs(diff[1]) - polygon.climb
            d = d * d if d > 0 else 0.0
        else:
            d = sum(v * v for v in diff)
        if d < nearest_d:
            nearest_d, nearest = d, closest
    if nearest is None:
        return False
    horizontal = math.hypot(pos[0] - nearest[0], pos[2] - nearest[2])
    return abs(nearest[1] - pos[1]) <= max_y_delta and horizontal <= 1e-2
