"""Navigation agents behind one interface (``reset``, ``start``, ``act``, ``state``;
:mod:`.base`), all driven by the same evaluator: the :mod:`.navigator` (an occupancy source, a
localizer and the planner) and RND. Which configuration makes which method is the method table's
(:mod:`cmn_taichi.evaluation.methods`).

Nothing heavy is imported here: the Taichi kernels must not load before Taichi is initialised.
"""
