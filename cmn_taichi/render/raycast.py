"""Closest-hit ray casting against a triangle mesh, in Taichi.

Rays are traced in packets of :data:`PACKET_SIZE`: a packet walks the BVH once, visiting every
node that any of its rays enters, and each node and triangle test runs over all rays of the
packet in one inner loop that the compiler vectorises. For coherent rays (neighbouring pixels of
a camera) this is several times faster than tracing rays one by one. The scene lives in two
Taichi ndarrays, so one compiled kernel serves every mesh; a caster keeps their host copies, so it
pickles and survives a new Taichi runtime (:class:`~cmn_taichi.runtime.TaichiCopies`).

(No ``from __future__ import annotations`` here: Taichi reads the kernels' annotations as types.)
"""

import time
from dataclasses import dataclass

import numpy as np
import taichi as ti

from cmn_taichi.errors import CmnError
from cmn_taichi.render.bvh import Bvh, build_bvh
from cmn_taichi.runtime import TaichiCopies

PACKET_SIZE = 16
"""Rays traced together (4 x 4 pixels of a panorama view)."""

STACK_SIZE = 64
"""Entries of the traversal stack: at most one per tree level, and the build bounds the depth
by 32 + log2(F) < 64 (:data:`cmn_taichi.render.bvh.MEDIAN_SPLIT_DEPTH`)."""

BLOCK_DIM = 64
"""Packets per scheduling block: small blocks keep both CPU threads busy to the end."""

NO_HIT = 1e30
"""Finite stand-in for infinity inside the kernels (fast math assumes no infinities)."""

_TINY_DIRECTION = 1e-18
_BARYCENTRIC_SLACK = 1e-6  # closes cracks between triangles that share an edge
_FAR_AWAY = 1e18  # where the boxes of empty leaves sit, out of every ray's reach

NODE_WIDTH = 16
"""Floats per node: box of child 0 (min xyz, max xyz), box of child 1, two child references
(int32 bits), two unused."""

TRIANGLE_WIDTH = 12
"""Floats per triangle: corner p0, edges p1 - p0 and p2 - p0, face index (int32 bits), unused."""

NodeArray = ti.types.ndarray(dtype=ti.types.vector(NODE_WIDTH, ti.f32), ndim=1)
TriangleArray = ti.types.ndarray(dtype=ti.types.vector(TRIANGLE_WIDTH, ti.f32), ndim=1)

_Lanes = ti.types.vector(PACKET_SIZE, ti.f32)
_LaneIds = ti.types.vector(PACKET_SIZE, ti.i32)
_LaneVectors = ti.types.matrix(3, PACKET_SIZE, ti.f32)
Packet = ti.types.struct(
    origin=_LaneVectors,
    direction=_LaneVectors,
    t=_Lanes,
    slot=_LaneIds,
    u=_Lanes,
    v=_Lanes,
)
"""The rays of one packet, by lane: origin and direction (3 x P), and the closest hit so far:
``t`` (starts at the ray's t_max), leaf ``slot`` (-1: none) and barycentrics ``u``, ``v``."""


@dataclass
class RayHits:
    """Closest hits of a batch of rays.

    Attributes:
        t: (N,) float32 hit parameter, in units of the ray direction's length (the distance [m]
            for unit directions); inf on a miss.
        triangle: (N,) int32 index of the hit triangle, -1 on a miss.
        barycentric: (N, 2) float32 (u, v) of the hit, point = (1-u-v) p0 + u p1 + v p2
            (Open3D's ``primitive_uvs``); zero on a miss.
    """

    t: np.ndarray
    triangle: np.ndarray
    barycentric: np.ndarray


def pack_scene(triangles: np.ndarray, bvh: Bvh) -> tuple[np.ndarray, np.ndarray]:
    """Lay a BVH and its triangles out as the traversal kernel reads them.

    Args:
        triangles: (F, 3, 3) corner positions [m].
        bvh: the tree built over ``triangles``.

    Returns:
        nodes: (N, :data:`NODE_WIDTH`) float32; boxes padded outwards by about 1e-6 (relative,
            and 1e-6 m) so that rounding never loses a hit on a box face.
        tris: (max(F, 1), :data:`TRIANGLE_WIDTH`) float32 in leaf-slot order; degenerate
            triangles get zero edges, which no ray hits.
    """
    bounds = bvh.child_bounds.astype(np.float64)
    bounds[bounds[:, :, 0, 0] > bounds[:, :, 1, 0]] = _FAR_AWAY  # empty leaves
    pad = 1e-6 * (np.abs(bounds) + 1.0)
    lo, hi = bounds[:, :, 0] - pad[:, :, 0], bounds[:, :, 1] + pad[:, :, 1]
    nodes = np.zeros((bvh.num_nodes, NODE_WIDTH), np.float32)
    nodes[:, 0:3], nodes[:, 3:6] = lo[:, 0], hi[:, 0]
    nodes[:, 6:9], nodes[:, 9:12] = lo[:, 1], hi[:, 1]
    nodes[:, 12:14] = bvh.child_refs.astype(np.int32).view(np.float32)

    corners = np.asarray(triangles, np.float64).reshape(-1, 3, 3)[bvh.triangle_order]
    edges = corners[:, 1:] - corners[:, :1]
    degenerate = ~np.any(np.cross(edges[:, 0], edges[:, 1]), axis=1)
    edges[degenerate] = 0.0
    tris = np.zeros((max(corners.shape[0], 1), TRIANGLE_WIDTH), np.float32)
    tris[: corners.shape[0], 0:3] = corners[:, 0]
    tris[: corners.shape[0], 3:9] = edges.reshape(-1, 6)
    tris[: corners.shape[0], 9] = bvh.triangle_order.astype(np.int32).view(np.float32)
    return nodes, tris


@ti.func
def _min(a, b):
    # ti.min has NaN-aware semantics that cost extra instructions; no NaNs arise here.
    return ti.select(a < b, a, b)


@ti.func
def _max(a, b):
    return ti.select(a > b, a, b)


@ti.func
def _inverse(x):
    return 1.0 / ti.select(ti.abs(x) < _TINY_DIRECTION, _TINY_DIRECTION, x)


@ti.func
def new_packet() -> Packet:
    """An empty packet, to be filled lane by lane with :func:`set_ray`."""
    return Packet(
        origin=_LaneVectors(0.0),
        direction=_LaneVectors(0.0),
        t=_Lanes(NO_HIT),
        slot=_LaneIds(-1),
        u=_Lanes(0.0),
        v=_Lanes(0.0),
    )


@ti.func
def set_ray(packet: ti.template(), lane: ti.i32, origin, direction, t_max: ti.f32):
    """Put a ray (origin [m], direction, farthest hit parameter) into ``lane``."""
    for k in ti.static(range(3)):
        packet.origin[k, lane] = origin[k]
        packet.direction[k, lane] = direction[k]
    packet.t[lane] = ti.min(t_max, NO_HIT)


@ti.func
def _test_triangle(packet: ti.template(), tris: ti.template(), slot: ti.i32):
    """Moller-Trumbore test of one triangle against every lane; keeps the nearer hits."""
    tri = tris[slot]
    for lane in range(PACKET_SIZE):
        s = ti.Vector([packet.origin[k, lane] - tri[k] for k in ti.static(range(3))])
        d = ti.Vector([packet.direction[k, lane] for k in ti.static(range(3))])
        e1 = ti.Vector([tri[3], tri[4], tri[5]])
        e2 = ti.Vector([tri[6], tri[7], tri[8]])
        p = d.cross(e2)
        q = s.cross(e1)
        det = e1.dot(p)
        nonzero = det != 0.0
        inv_det = 1.0 / ti.select(nonzero, det, 1.0)
        u = s.dot(p) * inv_det
        v = d.dot(q) * inv_det
        t = e2.dot(q) * inv_det
        hit = (
            nonzero
            and u >= -_BARYCENTRIC_SLACK
            and v >= -_BARYCENTRIC_SLACK
            and u + v <= 1.0 + _BARYCENTRIC_SLACK
            and t > 0.0
            and t < packet.t[lane]
        )
        packet.t[lane] = ti.select(hit, t, packet.t[lane])
        packet.slot[lane] = ti.select(hit, slot, packet.slot[lane])
        packet.u[lane] = ti.select(hit, u, packet.u[lane])
        packet.v[lane] = ti.select(hit, v, packet.v[lane])


@ti.func
def trace_packet(nodes: ti.template(), tris: ti.template(), packet: ti.template()):
    """Find the closest hit of every ray of ``packet``, in place (t, slot, u, v).

    Nodes are visited depth first, the nearer child first; a popped node is skipped when it
    lies beyond every lane's closest hit so far. Positive floats order like their int32 bits,
    which turns the reductions over lanes into integer min/max that vectorise.
    """
    inv = _LaneVectors(0.0)
    for lane in range(PACKET_SIZE):
        for k in ti.static(range(3)):
            inv[k, lane] = _inverse(packet.direction[k, lane])
    stack = ti.Vector([0] * STACK_SIZE, ti.i32)
    stack_t = ti.Vector([0.0] * STACK_SIZE, ti.f32)
    size = 0
    ref = 0
    while True:
        if ref >= 0:
            node = nodes[ref]
            near_bits = ti.Vector([ti.bit_cast(NO_HIT, ti.i32)] * 2)
            for lane in range(PACKET_SIZE):
                for c in ti.static(range(2)):
                    t_near = 0.0
                    t_far = packet.t[lane]
                    for k in ti.static(range(3)):
                        t0 = (node[6 * c + k] - packet.origin[k, lane]) * inv[k, lane]
                        t1 = (node[6 * c + 3 + k] - packet.origin[k, lane]) * inv[k, lane]
                        t_near = _max(t_near, _min(t0, t1))
                        t_far = _min(t_far, _max(t0, t1))
                    entry = ti.select(t_near <= t_far, t_near, NO_HIT)
                    near_bits[c] = ti.min(near_bits[c], ti.bit_cast(entry, ti.i32))
            t_left = ti.bit_cast(near_bits[0], ti.f32)
            t_right = ti.bit_cast(near_bits[1], ti.f32)
            left = ti.bit_cast(node[12], ti.i32)
            right = ti.bit_cast(node[13], ti.i32)
            if t_left < NO_HIT and t_right < NO_HIT:
                if t_left <= t_right:
                    ref = left
                    stack[size], stack_t[size] = right, t_right
                else:
                    ref = right
                    stack[size], stack_t[size] = left, t_left
                size += 1
                continue
            elif t_left < NO_HIT:
                ref = left
                continue
            elif t_right < NO_HIT:
                ref = right
                continue
        else:
            code = -1 - ref
            first = code >> 4
            for slot in range(first, first + (code & 15)):
                _test_triangle(packet, tris, slot)
        far_bits = 0
        for lane in range(PACKET_SIZE):
            far_bits = ti.max(far_bits, ti.bit_cast(packet.t[lane], ti.i32))
        t_farthest = ti.bit_cast(far_bits, ti.f32)
        ref = 0  # the root, nobody's child: stands for "nothing left"
        while size > 0:
            size -= 1
            if stack_t[size] < t_farthest:
                ref = stack[size]
                break
        if ref == 0:
            break


@ti.func
def triangle_index(tris: ti.template(), slot: ti.i32) -> ti.i32:
    """Index in the mesh of the triangle in leaf ``slot`` (-1 for -1)."""
    index = -1
    if slot >= 0:
        index = ti.bit_cast(tris[slot][9], ti.i32)
    return index


@ti.kernel
def _cast_rays(
    nodes: NodeArray,
    tris: TriangleArray,
    origins: ti.types.ndarray(dtype=ti.math.vec3, ndim=1),
    directions: ti.types.ndarray(dtype=ti.math.vec3, ndim=1),
    t_max: ti.f32,
    t_hit: ti.types.ndarray(dtype=ti.f32, ndim=1),
    triangle: ti.types.ndarray(dtype=ti.i32, ndim=1),
    barycentric: ti.types.ndarray(dtype=ti.math.vec2, ndim=1),
):
    num_rays = origins.shape[0]
    ti.loop_config(block_dim=BLOCK_DIM)
    for p in range((num_rays + PACKET_SIZE - 1) // PACKET_SIZE):
        packet = new_packet()
        for lane in range(PACKET_SIZE):
            i = ti.min(p * PACKET_SIZE + lane, num_rays - 1)  # a short last packet repeats a ray
            set_ray(packet, lane, origins[i], directions[i], t_max)
        trace_packet(nodes, tris, packet)
        for lane in range(PACKET_SIZE):
            i = p * PACKET_SIZE + lane
            if i < num_rays:
                hit = packet.slot[lane] >= 0
                t_hit[i] = ti.select(hit, packet.t[lane], ti.math.inf)
                triangle[i] = triangle_index(tris, packet.slot[lane])
                barycentric[i] = ti.Vector([packet.u[lane], packet.v[lane]])


class RayCaster:
    """A triangle mesh on the Taichi side, ready for closest-hit queries.

    Taichi is initialised on the CPU if nothing did before (:func:`cmn_taichi.runtime.init_taichi`
    chooses another backend).

    Attributes:
        bvh: the tree over the triangles.
        scene: the packed nodes and triangles (see :func:`pack_scene`); ``scene.ndarrays()``
            are the Taichi ndarrays the kernels read.
        num_triangles: F.
        build_time_s: wall time of the BVH build [s].
    """

    def __init__(self, triangles: np.ndarray, max_leaf_size: int = 4) -> None:
        """Build the BVH over the triangles and upload the scene.

        Args:
            triangles: (F, 3, 3) corner positions [m].
            max_leaf_size: most triangles per BVH leaf.
        """
        triangles = np.asarray(triangles, np.float32).reshape(-1, 3, 3)
        start = time.perf_counter()
        self.bvh = build_bvh(triangles, max_leaf_size=max_leaf_size)
        self.build_time_s = time.perf_counter() - start
        self.num_triangles = int(triangles.shape[0])
        self.scene = TaichiCopies(*pack_scene(triangles, self.bvh))

    def cast(self, origins: np.ndarray, directions: np.ndarray, t_max: float = np.inf) -> RayHits:
        """Closest hit of every ray.

        Consecutive rays are traced together in packets: order them coherently (neighbouring
        pixels next to each other) for speed; any order gives the same hits. Incoherent rays
        (random origins and directions) trace at about half the speed of Open3D's.

        Args:
            origins: (N, 3) ray origins [m].
            directions: (N, 3) ray directions (any non-zero length).
            t_max: farthest hit parameter to report, in units of the direction's length.

        Returns:
            The hits; ``t`` is in units of each direction's length.
        """
        origins = np.ascontiguousarray(origins, np.float32).reshape(-1, 3)
        directions = np.ascontiguousarray(directions, np.float32).reshape(-1, 3)
        if origins.shape != directions.shape:
            raise CmnError(f"{len(origins)} ray origins but {len(directions)} directions")
        if not t_max > 0:
            raise CmnError(f"t_max must be positive, got {t_max}")
        n = origins.shape[0]
        hits = RayHits(
            np.full(n, np.inf, np.float32), np.full(n, -1, np.int32), np.zeros((n, 2), np.float32)
        )
        if n:
            _cast_rays(
                *self.scene.ndarrays(),
                origins,
                directions,
                min(float(t_max), NO_HIT),
                hits.t,
                hits.triangle,
                hits.barycentric,
            )
        return hits
