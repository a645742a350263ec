"""Navigation agents behind one interface (``reset``, ``act``, ``state``; :mod:`.base`), all
driven by the same evaluator. CMN, the RMN baselines and MCSE are configurations of the
:mod:`.navigator` (an occupancy source, a localizer and the planner); RND acts at random.

A method is an agent and the map it is handed (:func:`robot_map`): the coarse map itself, or, for
the authors' RMN, the coarse map rescaled to the house's true size with the privileged MPP.

Nothing heavy is imported here: the Taichi kernels must not load before Taichi is initialised.
"""

from __future__ import annotations

from dataclasses import replace

from cmn_taichi.config import AgentConfig, EnvConfig, MCSEConfig
from cmn_taichi.maps.coarse import OccupancyMap

METHODS = ("cmn", "rmn", "rmn-matched", "mcse", "rnd")
METHOD_HELP = {
    "cmn": "the Coarse Map Navigator: a belief on the coarse map, noisy transition (eq. 1)",
    "rmn": "the authors' Rescaled Map Navigator: the coarse map resized bilinearly to cells of "
    "one forward step (occupied where >= 0.8), its own 3 x 3 crop as the observation, exact "
    "match, w_obs = 1, p = 1",
    "rmn-matched": "our RMN ablation: nearest-neighbour rescaling, CMN's observation upsampled "
    "to the same ground, CMN's likelihood and weights, p = 1",
    "mcse": "Monte-Carlo Scale Estimation (Behzadian et al. 2015): a particle filter over "
    "position and the map's local scale, CMN's likelihood, the same planner",
    "rnd": "uniformly random actions",
}


def make_agent(
    method: str,
    config: AgentConfig = AgentConfig(),
    env: EnvConfig = EnvConfig(),
    occupancy=None,
    mcse: MCSEConfig = MCSEConfig(),
):
    """The agent of ``method`` (one of :data:`METHODS`); ``config`` holds CMN's parameters,
    which the RMN baselines take where the authors' code does not fix them. ``occupancy`` is
    where the local occupancy comes from (an :class:`~cmn_taichi.agents.occupancy.
    OccupancySource`; default the true crop, Task CG), a predictor for the map the method is
    handed in Tasks CI and HD. ``mcse`` holds MCSE's parameters."""
    from cmn_taichi.agents.localizer import GridLocalizer, ParticleLocalizer
    from cmn_taichi.agents.navigator import Navigator
    from cmn_taichi.agents.occupancy import TrueLocalOccupancy
    from cmn_taichi.agents.random_agent import RandomAgent

    occupancy = TrueLocalOccupancy() if occupancy is None else occupancy
    if method == "cmn":
        return Navigator(occupancy, GridLocalizer(config), config.tree_depth)
    if method == "rmn":  # its map is already rescaled (robot_map); the authors' parameters
        authors = replace(config, w_obs=1.0, w_trans=1.0, likelihood="exact")
        return Navigator(occupancy, GridLocalizer(authors, noisy=False), config.tree_depth)
    if method == "rmn-matched":
        if not isinstance(occupancy, TrueLocalOccupancy):
            raise ValueError("rmn-matched upsamples true crops; it has no image-based form")
        localizer = GridLocalizer(config, rescale_to=env.forward_step, noisy=False)
        return Navigator(occupancy, localizer, config.tree_depth)
    if method == "mcse":
        exact = config.likelihood == "exact"
        localizer = ParticleLocalizer(mcse, env.forward_step, exact)
        return Navigator(occupancy, localizer, config.tree_depth)
    if method == "rnd":
        return RandomAgent()
    raise ValueError(f"unknown method {method!r}; choose from {', '.join(METHODS)}")


def robot_map(
    method: str,
    coarse_map: OccupancyMap,
    env: EnvConfig = EnvConfig(),
    topdown_shape: tuple[int, int] | None = None,
) -> OccupancyMap:
    """The map ``method`` is handed: the authors' RMN is given the coarse map rescaled to cells
    of one forward step (the privileged MPP), in the shape of the house's top-down map at that
    size where known (:func:`cmn_taichi.maps.rescale.topdown_shape` of the navigable bounds the
    coarse map was made from); every other method the coarse map itself."""
    if method == "rmn":
        from cmn_taichi.maps.rescale import rescale_bilinear

        return rescale_bilinear(coarse_map, env.forward_step, topdown_shape)
    return coarse_map
