"""Bounding volume hierarchy over a triangle soup, built with the binned surface area heuristic.

The build is vectorised over all nodes of one depth at a time (NumPy), so a house of ~100k
triangles takes a fraction of a second. The result is a binary tree whose interior nodes hold
the boxes of both children, the layout that :mod:`cmn_taichi.render.raycast` traverses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cmn_taichi.errors import CmnError

MAX_LEAF_SIZE = 15
"""Most triangles a leaf may hold (a leaf reference packs its count into 4 bits)."""

MEDIAN_SPLIT_DEPTH = 32
"""Below this depth nodes split at their median, which bounds the tree's depth (and so the
traversal stack) by 32 + log2(F) whatever the triangles."""


@dataclass
class Bvh:
    """A binary BVH with child boxes stored in the parent.

    Attributes:
        child_bounds: (N, 2, 2, 3) float32 boxes of each interior node's children,
            indexed [node, child, min/max, xyz] [m].
        child_refs: (N, 2) int32 references to the children: ``r >= 0`` is interior node ``r``;
            ``r < 0`` is a leaf, ``-1 - r = 16 * first + count`` (see :func:`leaf_ref`).
        triangle_order: (F,) int64 original triangle index of each leaf slot.
        depth: number of levels below the root.
    """

    child_bounds: np.ndarray
    child_refs: np.ndarray
    triangle_order: np.ndarray
    depth: int

    @property
    def num_nodes(self) -> int:
        return int(self.child_refs.shape[0])


def leaf_ref(first: np.ndarray | int, count: np.ndarray | int) -> np.ndarray:
    """Reference to a leaf holding leaf slots ``first .. first + count - 1``."""
    return (-1 - (np.asarray(first, np.int64) * 16 + count)).astype(np.int32)


def _surface_area(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Half the surface area of boxes whose corners lie along the first axis: (3, ...)."""
    ext = np.maximum(hi - lo, 0.0)
    return ext[0] * ext[1] + ext[1] * ext[2] + ext[2] * ext[0]


def _running_min(values: np.ndarray) -> np.ndarray:
    """Inclusive running minimum along the first axis (a loop: ``accumulate`` is slower here)."""
    out = values.copy()
    for k in range(1, out.shape[0]):
        np.minimum(out[k - 1], out[k], out=out[k])
    return out


def _best_splits(
    tri_box: np.ndarray, count: np.ndarray, num_bins: int
) -> tuple[np.ndarray, np.ndarray]:
    """Binned SAH over the triangles of several nodes at once.

    Args:
        tri_box: (E, 9) box of each triangle in the nodes: min xyz, max xyz, centre xyz [m];
            each node's triangles contiguous, nodes in order.
        count: (A,) triangles in each node.
        num_bins: K, bins per axis.

    Returns:
        cost: (A,) of the best split, the sum over both sides of half-area times triangle count
            (inf where the centroids of a node coincide);
        goes_left: (E,) whether each triangle lies left of its node's best split.
    """
    num_segs = count.size
    seg_first = np.cumsum(count) - count
    centroid = tri_box[:, 6:]
    cmin = np.minimum.reduceat(centroid, seg_first, axis=0)
    extent = np.maximum.reduceat(centroid, seg_first, axis=0) - cmin
    scale = np.divide(num_bins * (1.0 - 1e-6), extent, out=np.zeros_like(extent), where=extent > 0)
    bins = (centroid - np.repeat(cmin, count, axis=0)) * np.repeat(scale, count, axis=0)
    bins = np.minimum(bins.astype(np.int64), num_bins - 1)  # >= 0 already

    # Per corner coordinate, bin and (node, axis) column: counts and boxes, laid out
    # [coordinate, bin, column] so that the sweeps below run over long contiguous rows.
    num_cols = 3 * num_segs
    cell = (bins * num_cols + np.repeat(np.arange(0, num_cols, 3), count)[:, None]).ravel()
    cell += np.tile(np.arange(3), count.sum())
    counts = np.bincount(cell, minlength=num_bins * num_cols).reshape(num_bins, num_cols)
    box = np.full((6, num_bins, num_cols), np.inf, np.float32)
    for k in range(6):  # min of the min corners, and of the max corners negated
        value = tri_box[:, k] if k < 3 else -tri_box[:, k]
        np.minimum.at(box[k].reshape(-1), cell, np.repeat(value, 3))

    left = _running_min(box[:, :-1].swapaxes(0, 1))  # (K-1, 6, 3A)
    right = _running_min(box[:, :0:-1].swapaxes(0, 1))[::-1]
    n_left = np.cumsum(counts[:-1], axis=0)
    n_right = counts.sum(axis=0) - n_left
    with np.errstate(invalid="ignore", over="ignore"):
        cost = _surface_area(left[:, :3].swapaxes(0, 1), -left[:, 3:].swapaxes(0, 1)) * n_left
        cost += _surface_area(right[:, :3].swapaxes(0, 1), -right[:, 3:].swapaxes(0, 1)) * n_right
    cost = np.where((n_left > 0) & (n_right > 0), cost, np.inf)  # (K-1, 3A)

    per_node = cost.reshape(num_bins - 1, num_segs, 3).transpose(1, 2, 0).reshape(num_segs, -1)
    best = np.argmin(per_node, axis=1)
    axis, split = np.divmod(best, num_bins - 1)
    elem_bin = np.take(bins.ravel(), np.arange(0, bins.size, 3) + np.repeat(axis, count))
    goes_left = elem_bin <= np.repeat(split, count)
    return per_node[np.arange(num_segs), best], goes_left


def build_bvh(triangles: np.ndarray, max_leaf_size: int = 4, num_bins: int = 16) -> Bvh:
    """Build a BVH with the binned surface area heuristic, one tree level at a time.

    A node with more than ``max_leaf_size`` triangles splits where the SAH is lowest; the others
    are leaves (packet traversal tests a few triangles in a leaf about as fast as one, so
    splitting small nodes further does not pay, and stopping there saves build time).
    Degenerate triangles are kept like any other.

    Args:
        triangles: (F, 3, 3) corner positions [m].
        max_leaf_size: most triangles in a leaf (1 to 15).
        num_bins: SAH bins per axis.

    Returns:
        The tree; slot ``k`` of the leaves holds triangle ``triangle_order[k]``.
    """
    if not 1 <= max_leaf_size <= MAX_LEAF_SIZE:
        raise CmnError(f"max_leaf_size must be in 1..{MAX_LEAF_SIZE}, got {max_leaf_size}")
    tri = np.asarray(triangles, dtype=np.float32).reshape(-1, 3, 3)
    if not np.all(np.isfinite(tri)):
        raise CmnError("triangle corners must be finite")
    num_tri = tri.shape[0]
    if num_tri >= 2**27:  # leaf references pack 16 * first + count into an int32
        raise CmnError(f"at most 2**27 triangles, got {num_tri}")
    lo = np.minimum(np.minimum(tri[:, 0], tri[:, 1]), tri[:, 2])
    hi = np.maximum(np.maximum(tri[:, 0], tri[:, 1]), tri[:, 2])
    tri_boxes = np.concatenate([lo, hi, 0.5 * (lo + hi)], axis=1)
    order = np.arange(num_tri, dtype=np.int64)

    # Nodes are numbered as created, level by level (the root is 0, siblings are adjacent);
    # each owns a range of ``order``. ``levels`` collects their ranges and boxes. ``elem`` and
    # ``tri_box`` hold the triangles of the nodes still to split, node after node.
    start, count = np.zeros(1, np.int64), np.array([num_tri], np.int64)
    box = np.concatenate([lo.min(axis=0), hi.max(axis=0)])[None] if num_tri else np.zeros((1, 6))
    levels: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = [
        (start, count, box.astype(np.float32))
    ]
    splits = []  # per level: (parent ids, id of each parent's left child; the right is next)
    ids, next_id, depth = np.zeros(1, np.int64), 1, 0
    elem, tri_box = order.copy(), tri_boxes
    open_ = count > max_leaf_size
    while np.any(open_):
        if not np.all(open_):
            inside = np.flatnonzero(np.repeat(open_, count))
            elem, tri_box = np.take(elem, inside), np.take(tri_box, inside, axis=0)
        ids, start, count = ids[open_], start[open_], count[open_]
        seg_first = np.cumsum(count) - count
        seg = np.repeat(np.arange(ids.size), count)
        # Deep levels hold many small nodes: fewer bins there keep the work per triangle flat.
        level_bins = int(np.clip(elem.size // ids.size, 2, num_bins))
        cost, goes_left = _best_splits(tri_box, count, level_bins)
        median = ~np.isfinite(cost) | (depth >= MEDIAN_SPLIT_DEPTH)
        if np.any(median):
            goes_left = _median_partition(tri_box[:, 6:], seg, count, median, goes_left)

        # Stable partition of each node's range: lefts first, then rights.
        n_left = np.add.reduceat(goes_left.astype(np.int64), seg_first)
        rank_l = np.cumsum(goes_left) - goes_left
        rank_r = np.cumsum(~goes_left) - ~goes_left
        rank_l -= np.repeat(rank_l[seg_first], count)
        rank_r -= np.repeat(rank_r[seg_first], count)
        local = np.repeat(seg_first, count) + np.where(
            goes_left, rank_l, np.repeat(n_left, count) + rank_r
        )
        order[local + np.repeat(start - seg_first, count)] = elem
        moved = np.empty_like(local)
        moved[local] = np.arange(local.size)
        elem, tri_box = elem[moved], np.take(tri_box, moved, axis=0)

        start = np.stack([start, start + n_left], axis=1).ravel()
        count = np.stack([n_left, count - n_left], axis=1).ravel()
        child_first = np.cumsum(count) - count
        box = np.concatenate(
            [
                np.minimum.reduceat(tri_box[:, :3], child_first, axis=0),
                np.maximum.reduceat(tri_box[:, 3:6], child_first, axis=0),
            ],
            axis=1,
        )
        children = np.arange(next_id, next_id + count.size)
        splits.append((ids, children[::2]))
        levels.append((start, count, box))
        ids = children
        next_id += count.size
        depth += 1
        open_ = count > max_leaf_size
    return _flatten(levels, splits, order, depth)


def _median_partition(
    centroid: np.ndarray,
    seg: np.ndarray,
    count: np.ndarray,
    median: np.ndarray,
    goes_left: np.ndarray,
) -> np.ndarray:
    """Send the lower half (by centroid on the widest axis) of ``median`` nodes to the left."""
    idx = np.flatnonzero(median[seg])
    c, s = centroid[idx], seg[idx]  # ``s`` is sorted: each node's elements are contiguous
    nodes, first = np.unique(s, return_index=True)
    widest = np.zeros(median.size, np.int64)
    widest[nodes] = np.argmax(
        np.maximum.reduceat(c, first, axis=0) - np.minimum.reduceat(c, first, axis=0), axis=1
    )
    by_centroid = np.lexsort((c[np.arange(idx.size), widest[s]], s))
    rank = np.empty_like(by_centroid)
    rank[by_centroid] = np.arange(idx.size)
    node_first = np.zeros(median.size, np.int64)
    node_first[nodes] = first
    out = goes_left.copy()
    out[idx] = rank - node_first[s] < count[s] // 2
    return out


def _flatten(
    levels: list[tuple[np.ndarray, np.ndarray, np.ndarray]],
    splits: list[tuple[np.ndarray, np.ndarray]],
    order: np.ndarray,
    depth: int,
) -> Bvh:
    """Number the interior nodes and write each one's child boxes and references."""
    start, count, box = (np.concatenate(parts) for parts in zip(*levels, strict=True))
    if not splits:
        # The root is a leaf (or the mesh is empty): one interior node, the second child empty.
        bounds = np.empty((1, 2, 2, 3), np.float32)
        bounds[0, 0, 0], bounds[0, 0, 1] = box[0, :3], box[0, 3:]
        bounds[0, 1, 0], bounds[0, 1, 1] = np.inf, -np.inf
        refs = np.array([[leaf_ref(0, count[0]), leaf_ref(0, 0)]], np.int32)
        return Bvh(bounds, refs, order, depth=0)
    parents = np.concatenate([p for p, _ in splits])
    first_child = np.concatenate([c for _, c in splits])
    interior_id = np.full(start.size, -1, np.int64)
    interior_id[parents] = np.arange(parents.size)
    child = np.stack([first_child, first_child + 1], axis=1)  # (N, 2) node ids
    bounds = np.stack([box[child, :3], box[child, 3:]], axis=2).astype(np.float32)
    refs = np.where(
        interior_id[child] >= 0, interior_id[child], leaf_ref(start[child], count[child])
    ).astype(np.int32)
    return Bvh(bounds, refs, order, depth=depth)
