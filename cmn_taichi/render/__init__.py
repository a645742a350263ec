"""What the robot sees: a BVH over the house's triangles (:mod:`~cmn_taichi.render.bvh`), the
Taichi ray caster that traverses it (:mod:`~cmn_taichi.render.raycast`), and the 4-view
panoramas rendered with it (:mod:`~cmn_taichi.render.panorama`)."""
