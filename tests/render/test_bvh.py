"""The BVH build: every triangle in exactly one leaf, boxes that enclose what they hold."""

import numpy as np
import pytest
from render_scenes import box_triangles

from cmn_taichi.errors import CmnError
from cmn_taichi.render.bvh import MEDIAN_SPLIT_DEPTH, Bvh, build_bvh


def walk(bvh: Bvh):
    """Yield (box min, box max, leaf slots or None, depth) for every child of every node."""
    stack = [(0, 1)]
    while stack:
        node, depth = stack.pop()
        for c in range(2):
            lo, hi = bvh.child_bounds[node, c]
            ref = int(bvh.child_refs[node, c])
            if ref >= 0:
                yield lo, hi, None, depth
                stack.append((ref, depth + 1))
            else:
                first, count = divmod(-1 - ref, 16)
                yield lo, hi, np.arange(first, first + count), depth


def subtree_slots(bvh: Bvh, node: int) -> np.ndarray:
    slots, stack = [], [node]
    while stack:
        n = stack.pop()
        for ref in bvh.child_refs[n]:
            if ref >= 0:
                stack.append(int(ref))
            else:
                first, count = divmod(-1 - int(ref), 16)
                slots.extend(range(first, first + count))
    return np.array(slots, np.int64)


def check_tree(triangles: np.ndarray, bvh: Bvh, max_leaf_size: int) -> None:
    triangles = np.asarray(triangles, np.float32)
    np.testing.assert_array_equal(np.sort(bvh.triangle_order), np.arange(len(triangles)))
    seen = []
    for lo, hi, slots, _ in walk(bvh):
        if slots is None or len(slots) == 0:  # interior, or the empty leaf of a leaf root
            continue
        assert len(slots) <= max_leaf_size
        corners = triangles[bvh.triangle_order[slots]].reshape(-1, 3)
        np.testing.assert_array_equal(corners.min(axis=0), lo)
        np.testing.assert_array_equal(corners.max(axis=0), hi)
        seen.extend(slots)
    np.testing.assert_array_equal(np.sort(seen), np.arange(len(triangles)))
    # An interior child's box is the union of its own children's boxes (so, by induction,
    # the tight box of its subtree, leaves being tight).
    node, c = np.nonzero(bvh.child_refs >= 0)
    inner = bvh.child_bounds[bvh.child_refs[node, c]]  # (K, 2 children, min/max, xyz)
    np.testing.assert_array_equal(bvh.child_bounds[node, c, 0], inner[:, :, 0].min(axis=1))
    np.testing.assert_array_equal(bvh.child_bounds[node, c, 1], inner[:, :, 1].max(axis=1))


@pytest.mark.parametrize("max_leaf_size", [1, 4, 8])
def test_room_tree_is_complete_and_tight(room, max_leaf_size):
    bvh = build_bvh(room, max_leaf_size=max_leaf_size)
    check_tree(room, bvh, max_leaf_size)
    assert bvh.num_nodes >= len(room) / max_leaf_size - 1


def test_sah_separates_two_distant_clusters():
    near = box_triangles([0, 0, 0], [1, 1, 1])
    far = box_triangles([100, 0, 0], [101, 1, 1])
    bvh = build_bvh(np.concatenate([near, far]))
    root_children = [subtree_slots(bvh, int(r)) for r in bvh.child_refs[0]]
    groups = [set(bvh.triangle_order[s] // 12) for s in root_children]
    assert sorted(map(sorted, groups)) == [[0], [1]]


def test_identical_triangles_still_split_with_bounded_depth():
    triangles = np.repeat(box_triangles([0, 0, 0], [1, 1, 1])[:1], 5000, axis=0)
    bvh = build_bvh(triangles, max_leaf_size=4)
    check_tree(triangles, bvh, 4)
    assert bvh.depth <= MEDIAN_SPLIT_DEPTH + np.ceil(np.log2(len(triangles)))


def test_degenerate_triangles_are_kept():
    rng = np.random.default_rng(0)
    points = rng.uniform(0, 5, (300, 1, 3)).astype(np.float32)
    degenerate = np.concatenate(
        [np.repeat(points[:150], 3, axis=1), points[150:] * [[1], [2], [3]]]
    )
    triangles = np.concatenate([box_triangles([0, 0, 0], [1, 2, 3]), degenerate])
    check_tree(triangles, build_bvh(triangles), 4)


def test_tiny_meshes():
    for count in (0, 1, 3):
        triangles = box_triangles([0, 0, 0], [1, 1, 1])[:count]
        bvh = build_bvh(triangles)
        check_tree(triangles, bvh, 4)
        assert bvh.num_nodes == 1  # the root is a leaf


def test_bad_input_is_refused():
    triangles = box_triangles([0, 0, 0], [1, 1, 1])
    with pytest.raises(CmnError):
        build_bvh(triangles, max_leaf_size=16)
    triangles[3, 1, 2] = np.nan
    with pytest.raises(CmnError):
        build_bvh(triangles)
