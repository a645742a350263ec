"""Habitat's navigation meshes: the ``.navmesh`` files habitat-sim's ``PathFinder.save_nav_mesh``
writes, read into their walkable polygons, and navigability decided as Habitat decides it.

**The file** (habitat-sim ``PathFinder.cpp``; Recast/Detour ``DetourNavMesh.h``, all
little-endian): a set header (magic ``MSET``, version 1 or 2, the tile count and Detour's
``dtNavMeshParams``), for version 2 the ``NavMeshSettings`` it was built with, then per tile a
tile reference and a data size, and the tile's data: ``dtMeshHeader``, then the vertices, the
polygons, their links, the detail meshes, the detail vertices, the detail triangles, the
bounding-volume tree and the off-mesh connections, each section padded to 4 bytes.

**Navigable** (``PathFinder::isNavigable``): a point is navigable when the nearest polygon
(Detour's ``findNearestPoly``: within 2 m horizontally and 4 m vertically, the distance to a
polygon the point lies over being its height above it less the climb height) holds, at its
point closest to the query, a point within 1 cm horizontally and ``max_y_delta`` (0.5 m)
vertically. The closest point of a polygon the query lies over (``dtPointInPolygon`` on the
polygon's corners) has the query's x and z and the height of the first detail triangle under
it; of another, it is the nearest point of the detail mesh's boundary edges (nearest in x and
z). Polygons take part as Habitat's filter lets them: walkable (flag 0x01), not an off-mesh
connection, and of an area of at least 1e-5 m^2 (Habitat disables the others on load). A
nearest polygon farther than ``max_y_delta`` cannot leave the point navigable, so only
polygons that near are searched: the same answer, for far fewer distances.

**The top-down view** (``PathFinder::getTopDownView``): the bounds are the union of the tiles'
header bounds; ``int(span / mpp)`` samples along x and z in float32, the first at the bounds'
minimum corner, each next one ``mpp`` on by float32 addition, as Habitat's loop steps.

Everything here is in Habitat's frame (y up); :mod:`cmn_taichi.scene.habitat_frame` turns it
into ours.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cmn_taichi.config import MAX_GRID_CELLS
from cmn_taichi.errors import CmnError
from cmn_taichi.grid import GridSpec
from cmn_taichi.scene.navigable import NavigableSpace, largest_part

SET_MAGIC = ord("M") << 24 | ord("S") << 16 | ord("E") << 8 | ord("T")
TILE_MAGIC = ord("D") << 24 | ord("N") << 16 | ord("A") << 8 | ord("V")
TILE_VERSION = 7  # Detour's DT_NAVMESH_VERSION
SET_HEADER = struct.Struct("<3i3f2f2i")  # magic, version, tiles; dtNavMeshParams
SETTINGS = struct.Struct("<13f4?")  # habitat-sim's NavMeshSettings (version 2)
SETTINGS_FIELDS = (
    "cell_size", "cell_height", "agent_height", "agent_radius", "agent_max_climb",
    "agent_max_slope", "region_min_size", "region_merge_size", "edge_max_len",
    "edge_max_error", "verts_per_poly", "detail_sample_dist", "detail_sample_max_error",
    "filter_low_hanging_obstacles", "filter_ledge_spans", "filter_walkable_low_height_spans",
    "include_static_objects",
)  # fmt: skip
TILE_HEADER = struct.Struct("<Ii")  # dtTileRef (32-bit poly refs, Detour's default), size
MESH_HEADER = struct.Struct("<5iI9i3f3f3ff")  # dtMeshHeader
VERTS_PER_POLYGON = 6  # DT_VERTS_PER_POLYGON
POLY = np.dtype(
    [
        ("first_link", "<u4"),
        ("verts", "<u2", VERTS_PER_POLYGON),
        ("neis", "<u2", VERTS_PER_POLYGON),
        ("flags", "<u2"),
        ("vert_count", "u1"),
        ("area_and_type", "u1"),
    ]
)
DETAIL = np.dtype(
    [("vert_base", "<u4"), ("tri_base", "<u4"), ("vert_count", "u1"), ("tri_count", "u1"),
     ("pad", "u2")]
)  # fmt: skip
LINK_SIZE = 12  # dtLink's bytes (the links are skipped; what follows them is read)
WALKABLE_FLAG = 0x01  # Habitat's POLYFLAGS_WALK, the only flag its filter includes
OFF_MESH_TYPE = 1  # DT_POLYTYPE_OFFMESH_CONNECTION
MIN_POLY_AREA = 1e-5  # [m^2]: Habitat disables smaller polygons
HORIZONTAL_TOLERANCE = 1e-2  # isNavigable: the projected point within this in x, z [m]
MAX_Y_DELTA = 0.5  # isNavigable's and get_topdown_view's default [m]
_HEIGHT_EPS = 1e-6  # dtClosestHeightPointTriangle's degenerate-triangle threshold
_BUCKET = 1.0  # [m]: the points are bucketed on a grid of this for the search


@dataclass(frozen=True)
class Polygon:
    """One walkable polygon (Habitat frame).

    Attributes:
        corners: (n, 3) its corners, in order (convex, n <= 6).
        triangles: (T, 3, 3) its detail triangles, in the file's order.
        edges: (E, 2, 3) its detail edges in Detour's order (per triangle: edges 2, 0, 1).
        boundary: (E,) bool: which edges lie on the polygon's boundary.
        climb: the tile's walkable climb [m].
    """

    corners: np.ndarray
    triangles: np.ndarray
    edges: np.ndarray
    boundary: np.ndarray
    climb: float

    @property
    def area(self) -> float:
        """The detail triangles' area [m^2], as Habitat sums it."""
        return float(_triangle_areas(self.triangles).sum())

    @property
    def lower(self) -> np.ndarray:
        return np.minimum(self.corners.min(axis=0), self.triangles.reshape(-1, 3).min(axis=0))

    @property
    def upper(self) -> np.ndarray:
        return np.maximum(self.corners.max(axis=0), self.triangles.reshape(-1, 3).max(axis=0))


@dataclass(frozen=True)
class Level:
    """A floor of a navmesh: a height where walkable area gathers (Habitat frame)."""

    height: float  # [m], Habitat's y
    area: float  # walkable area within MAX_Y_DELTA of it [m^2]


@dataclass(frozen=True)
class NavMesh:
    """A Habitat navigation mesh's walkable polygons.

    Attributes:
        source: the file it was read from.
        polygons: the polygons Habitat's filter lets through.
        bounds: ((3,), (3,)) float32: the union of the tiles' header bounds, Habitat's
            ``pathfinder.get_bounds()``.
        version: the set format's version (1, or 2 with ``settings``).
        settings: the NavMeshSettings of a version-2 file, else None.
    """

    source: str
    polygons: tuple[Polygon, ...]
    bounds: tuple[np.ndarray, np.ndarray]
    version: int
    settings: dict | None = None

    def levels(self, separation: float = 1.0, min_share: float = 0.1) -> list[Level]:
        """Its floors, lowest first: heights (0.05 m bins of the detail triangles' area by
        their mean height) holding the most area within ``separation`` [m], each with at least
        ``min_share`` of the largest one's area."""
        tris = np.concatenate([p.triangles for p in self.polygons]).astype(np.float64)
        areas = _triangle_areas(tris)
        heights = tris[:, :, 1].mean(axis=1)
        bins = np.round(heights / 0.05).astype(np.int64)
        keys, inverse = np.unique(bins, return_inverse=True)
        per_bin = np.bincount(inverse, weights=areas)
        levels: list[Level] = []
        for index in np.argsort(-per_bin, kind="stable"):
            height = float(keys[index] * 0.05)
            if any(abs(height - level.height) < separation for level in levels):
                continue
            near = np.abs(heights - height) <= MAX_Y_DELTA
            levels.append(Level(height, float(areas[near].sum())))
        largest = max(level.area for level in levels)
        return sorted(
            (lv for lv in levels if lv.area >= min_share * largest), key=lambda lv: lv.height
        )

    def is_navigable(self, points, max_y_delta: float = MAX_Y_DELTA) -> np.ndarray:
        """(N,) bool: Habitat's ``is_navigable`` of each of the (N, 3) points (Habitat frame)."""
        return ~np.isnan(self.navigable_heights(points, max_y_delta))

    def navigable_heights(self, points, max_y_delta: float = MAX_Y_DELTA) -> np.ndarray:
        """(N,) for each of the (N, 3) points, the height of the navmesh's point nearest to it
        (``snap_point``'s y) where the point is navigable (:meth:`is_navigable`), else NaN."""
        p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        best = np.full(len(p), np.inf)  # the nearest polygon's distance so far
        height = np.full(len(p), np.nan)  # the height of its closest point
        horizontal = np.full(len(p), np.inf)  # its horizontal distance
        if len(p) == 0 or not self.polygons:
            return height
        # only a nearest polygon this near can leave a point navigable (see the module's note)
        reach = float(np.hypot(max_y_delta, HORIZONTAL_TOLERANCE)) + 1e-3
        buckets = _Buckets(p)
        for polygon in self.polygons:
            low = polygon.lower - [reach, reach + polygon.climb, reach]
            high = polygon.upper + [reach, reach + polygon.climb, reach]
            ids = buckets.within(low, high)
            if ids.size == 0:
                continue
            d, y, dh = _distances(polygon, p[ids])
            nearer = d < best[ids]
            ids = ids[nearer]
            best[ids], height[ids], horizontal[ids] = d[nearer], y[nearer], dh[nearer]
        navigable = (np.abs(p[:, 1] - height) <= max_y_delta) & (horizontal <= HORIZONTAL_TOLERANCE)
        return np.where(navigable, height, np.nan)

    def topdown_view(self, meters_per_pixel: float, height: float, eps: float = MAX_Y_DELTA):
        """Habitat's ``pathfinder.get_topdown_view(meters_per_pixel, height, eps)``: a bool grid,
        rows along +z and columns along +x, and its sample points' x (columns) and z (rows),
        float32 as Habitat steps them."""
        xs, zs = self.sample_points(meters_per_pixel)
        x, z = np.meshgrid(xs.astype(np.float64), zs.astype(np.float64))
        y = np.full(x.shape, float(np.float32(height)))
        grid = self.is_navigable(np.stack([x, y, z], axis=-1), eps).reshape(x.shape)
        return grid, xs, zs

    def sample_points(self, meters_per_pixel: float) -> tuple[np.ndarray, np.ndarray]:
        """The x (columns) and z (rows) of ``get_topdown_view``'s samples, float32."""
        low, high = self.bounds
        step = np.float32(meters_per_pixel)
        spans = np.abs(np.asarray(high, np.float64) - np.asarray(low, np.float64))
        if float(np.prod(spans[[0, 2]] / float(step))) > MAX_GRID_CELLS:
            raise CmnError(
                f"navmesh {self.source} spans {spans[0]:,.0f} x {spans[2]:,.0f} m: more than "
                f"the {MAX_GRID_CELLS:,} samples of {meters_per_pixel:g} m a view may hold"
            )
        axes = []
        for axis in (0, 2):
            span = np.float32(abs(low[axis] - high[axis]))
            count = int(span / step)  # C++'s float division, truncated to int
            values = np.empty(count, dtype=np.float32)
            current = np.float32(min(low[axis], high[axis]))
            for i in range(count):
                values[i] = current
                current = np.float32(current + step)
            axes.append(values)
        return axes[0], axes[1]


def read_navmesh(path: str | Path) -> NavMesh:
    """Read a Habitat ``.navmesh`` file.

    Raises:
        CmnError: the file is missing, is not a navmesh, or is cut short or corrupt.
    """
    path = Path(path)
    if not path.is_file():
        raise CmnError(f"navmesh file not found: {path}")
    data = path.read_bytes()
    try:
        return _parse(data, str(path))
    except (struct.error, ValueError, IndexError) as exc:
        raise CmnError(
            f"cannot read navmesh {path}: the file is cut short or corrupt ({exc})"
        ) from None


def _parse(data: bytes, source: str) -> NavMesh:
    if len(data) < SET_HEADER.size:
        raise CmnError(f"cannot read navmesh {source}: {len(data)} bytes, too short for a navmesh")
    magic, version, tiles, *_ = SET_HEADER.unpack_from(data, 0)
    if magic != SET_MAGIC:
        raise CmnError(f"cannot read navmesh {source}: not a Habitat navmesh (no MSET header)")
    if version not in (1, 2):
        raise CmnError(
            f"cannot read navmesh {source}: navmesh set version {version}; 1 or 2 is read"
        )
    offset, settings = SET_HEADER.size, None
    if version == 2:
        settings = dict(zip(SETTINGS_FIELDS, SETTINGS.unpack_from(data, offset), strict=True))
        offset += SETTINGS.size
    polygons: list[Polygon] = []
    low = high = None
    for _ in range(tiles):
        tile_ref, size = TILE_HEADER.unpack_from(data, offset)
        offset += TILE_HEADER.size
        if tile_ref == 0 or size == 0:
            break  # Habitat stops reading here too
        if offset + size > len(data):
            raise ValueError(f"a tile of {size} bytes runs past the end of the file")
        tile_low, tile_high, tile_polygons = _parse_tile(data[offset : offset + size])
        offset += size
        polygons += tile_polygons
        low = tile_low if low is None else np.minimum(low, tile_low)
        high = tile_high if high is None else np.maximum(high, tile_high)
    if low is None or high is None:
        raise CmnError(f"navmesh {source} holds no tile")
    if not polygons:
        raise CmnError(f"navmesh {source} has no walkable polygon")
    return NavMesh(source, tuple(polygons), (low, high), version, settings)


def _triangle_areas(triangles: np.ndarray) -> np.ndarray:
    """(T,) areas of (T, 3, 3) triangles, as Habitat's polyArea sums them."""
    t = np.asarray(triangles, dtype=np.float64)
    return 0.5 * np.linalg.norm(np.cross(t[:, 1] - t[:, 0], t[:, 2] - t[:, 1]), axis=1)


def _align4(n: int) -> int:
    return (n + 3) & ~3


def _parse_tile(tile: bytes) -> tuple[np.ndarray, np.ndarray, list[Polygon]]:
    """One tile's data: its header bounds and its walkable polygons."""
    h = MESH_HEADER.unpack_from(tile, 0)
    magic, version = h[0], h[1]
    if magic != TILE_MAGIC or version != TILE_VERSION:
        raise ValueError(f"a tile is not Detour navmesh data of version {TILE_VERSION}")
    counts = h[6:12]
    if min(counts) < 0:
        raise ValueError(f"a tile's header gives a negative count ({min(counts)})")
    poly_count, vert_count, max_links, detail_count, detail_verts, detail_tris = counts
    climb = float(h[17])
    low, high = np.array(h[18:21], np.float32), np.array(h[21:24], np.float32)
    if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high)) and np.all(low <= high)):
        raise ValueError(f"a tile's header bounds are not finite and ordered ({low}, {high})")
    if not np.isfinite(climb):
        raise ValueError(f"a tile's walkable climb is not finite ({climb})")
    offset = _align4(MESH_HEADER.size)

    def take(count: int, dtype, item: int):
        nonlocal offset
        array = np.frombuffer(tile, dtype=dtype, count=count, offset=offset)
        offset += _align4(count * item)
        return array

    verts = take(3 * vert_count, "<f4", 4).reshape(-1, 3)
    polys = take(poly_count, POLY, POLY.itemsize)
    offset += _align4(max_links * LINK_SIZE)
    details = take(detail_count, DETAIL, DETAIL.itemsize)
    dverts = take(3 * detail_verts, "<f4", 4).reshape(-1, 3)
    dtris = take(4 * detail_tris, "u1", 1).reshape(-1, 4)
    polygons = []
    for index, poly in enumerate(polys):
        if poly["area_and_type"] >> 6 == OFF_MESH_TYPE or not poly["flags"] & WALKABLE_FLAG:
            continue
        if index >= len(details):
            raise ValueError(f"polygon {index} has no detail mesh")
        polygon = _polygon(poly, details[index], verts, dverts, dtris, climb)
        if polygon.area >= MIN_POLY_AREA:
            polygons.append(polygon)
    return low, high, polygons


def _polygon(poly, detail, verts, dverts, dtris, climb: float) -> Polygon:
    n = int(poly["vert_count"])
    corners = verts[poly["verts"][:n]]
    base, count = int(detail["tri_base"]), int(detail["tri_count"])
    tris = dtris[base : base + count]

    def vertex(k: int) -> np.ndarray:
        return corners[k] if k < n else dverts[int(detail["vert_base"]) + k - n]

    triangles = np.array([[vertex(int(k)) for k in t[:3]] for t in tris], np.float32).reshape(
        -1, 3, 3
    )
    edges, boundary = [], []
    for t, tri in zip(tris, triangles, strict=True):
        for k, j in ((0, 2), (1, 0), (2, 1)):  # Detour's loop: k = 0, j = 2; j = k++
            edges.append((tri[j], tri[k]))
            boundary.append(bool((int(t[3]) >> (2 * j)) & 0x01))  # DT_DETAIL_EDGE_BOUNDARY
    return Polygon(
        corners=np.asarray(corners, np.float32),
        triangles=triangles,
        edges=np.array(edges, np.float32).reshape(-1, 2, 3),
        boundary=np.array(boundary, bool),
        climb=climb,
    )


class _Buckets:
    """Points bucketed on an x-z grid, for the points near a box."""

    def __init__(self, points: np.ndarray):
        self.points = points
        self.low = points[:, [0, 2]].min(axis=0)
        cells = np.floor((points[:, [0, 2]] - self.low) / _BUCKET).astype(np.int64)
        self.shape = cells.max(axis=0) + 1
        key = cells[:, 0] * self.shape[1] + cells[:, 1]
        self.order = np.argsort(key, kind="stable")
        self.starts = np.searchsorted(key[self.order], np.arange(self.shape[0] * self.shape[1] + 1))

    def within(self, low: np.ndarray, high: np.ndarray) -> np.ndarray:
        """Indices of the points inside the box [low, high], ascending."""
        first = np.floor((np.array([low[0], low[2]]) - self.low) / _BUCKET).astype(np.int64)
        last = np.floor((np.array([high[0], high[2]]) - self.low) / _BUCKET).astype(np.int64)
        first, last = np.maximum(first, 0), np.minimum(last, self.shape - 1)
        if np.any(first > last):
            return np.empty(0, np.int64)
        parts = [
            self.order[
                self.starts[i * self.shape[1] + first[1]] : self.starts[
                    i * self.shape[1] + last[1] + 1
                ]
            ]
            for i in range(first[0], last[0] + 1)
        ]
        ids = np.concatenate(parts)
        q = self.points[ids]
        inside = np.all((q >= low) & (q <= high), axis=1)
        return np.sort(ids[inside])


def _distances(polygon: Polygon, p: np.ndarray):
    """For (M, 3) points: findNearestPoly's distance to ``polygon``, and the height and the
    horizontal distance of its closest point."""
    over = _point_in_polygon(p, polygon.corners.astype(np.float64))
    d = np.empty(len(p))
    y = np.empty(len(p))
    dh = np.zeros(len(p))
    if over.any():
        y[over] = _height_over(polygon, p[over])
        d[over] = np.maximum(np.abs(p[over, 1] - y[over]) - polygon.climb, 0.0) ** 2
    if (~over).any():
        closest, dh_out = _nearest_on_edges(polygon.edges[polygon.boundary], p[~over])
        diff = p[~over] - closest
        d[~over] = np.einsum("ij,ij->i", diff, diff)
        y[~over] = closest[:, 1]
        dh[~over] = dh_out
    return d, y, dh


def _point_in_polygon(p: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Detour's dtPointInPolygon (crossings on x-z) of (M, 3) points."""
    inside = np.zeros(len(p), dtype=bool)
    n = len(corners)
    for i in range(n):
        vi, vj = corners[i], corners[i - 1]
        crosses = (vi[2] > p[:, 2]) != (vj[2] > p[:, 2])
        with np.errstate(divide="ignore", invalid="ignore"):
            x = (vj[0] - vi[0]) * (p[:, 2] - vi[2]) / (vj[2] - vi[2]) + vi[0]
        inside ^= crosses & (p[:, 0] < x)
    return inside


def _height_over(polygon: Polygon, p: np.ndarray) -> np.ndarray:
    """The height under (M, 3) points over the polygon: the first detail triangle holding each
    (dtClosestHeightPointTriangle), else the nearest point of any detail edge."""
    height = np.full(len(p), np.nan)
    for a, b, c in polygon.triangles.astype(np.float64):
        todo = np.isnan(height)
        if not todo.any():
            break
        v0, v1 = c - a, b - a
        denom = v0[0] * v1[2] - v0[2] * v1[0]
        if abs(denom) < _HEIGHT_EPS:
            continue
        v2 = p[todo] - a
        u = v1[2] * v2[:, 0] - v1[0] * v2[:, 2]
        v = v0[0] * v2[:, 2] - v0[2] * v2[:, 0]
        if denom < 0:
            denom, u, v = -denom, -u, -v
        hit = (u >= 0) & (v >= 0) & (u + v <= denom)
        rows = np.flatnonzero(todo)[hit]
        height[rows] = a[1] + (v0[1] * u[hit] + v1[1] * v[hit]) / denom
    missing = np.isnan(height)
    if missing.any():  # on an edge, by rounding: Detour takes the nearest detail edge
        closest, _ = _nearest_on_edges(polygon.edges, p[missing])
        height[missing] = closest[:, 1]
    return height


def _nearest_on_edges(edges: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For (M, 3) points, the point of the nearest (in x-z; the first of equals) of the (E, 2,
    3) edges (dtDistancePtSegSqr2D, then dtVlerp) and its horizontal distance."""
    a = edges[:, 0].astype(np.float64)
    b = edges[:, 1].astype(np.float64)
    ab = (b - a)[:, [0, 2]]
    length2 = np.einsum("ej,ej->e", ab, ab)
    ap = p[:, None, [0, 2]] - a[None, :, [0, 2]]
    t = np.einsum("mej,ej->me", ap, ab)
    t = np.where(length2 > 0, t / np.where(length2 > 0, length2, 1.0), t)
    t = np.clip(t, 0.0, 1.0)
    offset = a[None, :, [0, 2]] + t[..., None] * ab[None] - p[:, None, [0, 2]]
    d2 = np.einsum("mej,mej->me", offset, offset)
    nearest = np.argmin(d2, axis=1)
    rows = np.arange(len(p))
    tn = t[rows, nearest][:, None]
    closest = a[nearest] + tn * (b[nearest] - a[nearest])
    return closest, np.sqrt(d2[rows, nearest])


@dataclass(frozen=True)
class NavmeshFloor:
    """The floor of a navmesh that a world stands on, and the height it is sampled at.

    Attributes:
        navmesh: the navmesh.
        level: the floor taken.
        height: the sampling height of navigability (Habitat's y) [m]: the bounds' lowest
            height where the floor taken is the lowest and lies within MAX_Y_DELTA of it, as the
            authors call ``get_topdown_view``; else the floor's own height.
        reason: which floor was taken and why, for the user.
    """

    navmesh: NavMesh
    level: Level
    height: float
    reason: str


def choose_floor(navmesh: NavMesh, floor_height: float | None = None) -> NavmeshFloor:
    """The floor nearest ``floor_height`` (Habitat's y) [m], else the largest."""
    levels = navmesh.levels()
    if floor_height is None:
        level = max(levels, key=lambda lv: lv.area)
        why = "its only floor" if len(levels) == 1 else "the largest"
    else:
        level = min(levels, key=lambda lv: abs(lv.height - floor_height))
        why = f"the nearest to the floor height {floor_height:g} m"
    lowest = float(navmesh.bounds[0][1])
    if level == levels[0] and abs(level.height - lowest) <= MAX_Y_DELTA:
        height, how = lowest, "the bounds' lowest height, as the authors call get_topdown_view"
    else:
        height, how = level.height, "the floor's height"
    which = f"floor {levels.index(level) + 1} of {len(levels)}"
    reason = (
        f"{which} at y = {level.height:.2f} m ({why}, {level.area:.1f} m^2), sampled at "
        f"y = {height:.2f} m ({how})"
    )
    return NavmeshFloor(navmesh, level, height, reason)


def navigable_space_of_navmesh(
    floor: NavmeshFloor, cell_size: float, offset=(0.0, 0.0, 0.0)
) -> NavigableSpace:
    """Navigable space on a fine grid (our frame, less ``offset``, the mesh's recentring):
    each cell navigable where the navmesh is at its centre and the floor's sampling height
    (the navmesh is already the robot's radius from every obstacle), then the largest
    4-connected part.

    Raises:
        CmnError: nothing on the grid is navigable.
    """
    from cmn_taichi.scene.habitat_frame import from_habitat, to_habitat

    low, high = (from_habitat(b) for b in floor.navmesh.bounds)
    x_min, x_max = sorted((low[0], high[0]))
    y_min, y_max = sorted((low[1], high[1]))
    margin = 2 * cell_size
    dx, dy, dz = (float(v) for v in offset)
    cells = ((x_max - x_min) / cell_size + 5) * ((y_max - y_min) / cell_size + 5)
    if cells > MAX_GRID_CELLS:  # before the grid is made: a damaged header's bounds of 200 km
        raise CmnError(
            f"navmesh {floor.navmesh.source} spans {x_max - x_min:,.0f} x {y_max - y_min:,.0f} "
            f"m: more than the {MAX_GRID_CELLS:,} cells of {cell_size:g} m a grid may hold"
        )
    spec = GridSpec.covering(
        x_min - dx - margin,
        x_max - dx + margin,
        y_min - dy - margin,
        y_max - dy + margin,
        cell_size,
    )
    x, y = spec.cell_to_world(*np.indices(spec.shape))
    ours = np.stack([x + dx, y + dy, np.zeros_like(x)], axis=-1)
    points = to_habitat(ours)
    points[..., 1] = floor.height
    navigable = floor.navmesh.is_navigable(points.reshape(-1, 3)).reshape(spec.shape)
    if not navigable.any():
        raise CmnError(
            f"navmesh {floor.navmesh.source} has nothing navigable at y = {floor.height:.2f} m"
        )
    return NavigableSpace(
        spec, floor.level.height - dz, navigable, ~navigable, navigable, largest_part(navigable)
    )
