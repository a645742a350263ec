"""Localizers: where a batch of robots are on their map (paper IV-C).

A localizer keeps one belief per slot on the map it localizes on, starts it uniform when an
episode begins in the slot (``start``), moves it with the robots' actions (``predict``), corrects
it with local occupancy (``correct``) and gives the location estimate, the belief's most probable
cell (ties broken at random, paper IV-D). Each episode's random draws come from its own
generator, handed over at ``start``.
:class:`GridLocalizer` is the modified discrete Bayes filter, :class:`HeadingLocalizer` the same
over (cell, heading) for a robot not told its heading, :class:`ParticleLocalizer` MCSE's
particle filter.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Protocol

import numpy as np

from cmn_taichi.config import AgentConfig, EnvConfig, MCSEConfig
from cmn_taichi.maps.coarse import NearestFreeCell, OccupancyMap
from cmn_taichi.maps.rescale import rescale_nearest

if TYPE_CHECKING:  # imported where used: they need Taichi initialized
    from cmn_taichi.filter.heading_kernels import HeadingBayesFilter
    from cmn_taichi.filter.kernels import BatchBayesFilter
    from cmn_taichi.filter.particle_kernels import BatchParticleFilter


class Localizer(Protocol):
    map: OccupancyMap  # the map the beliefs live on

    def reset(self, coarse_map: OccupancyMap, batch: int) -> None:
        """``batch`` slots on ``coarse_map``."""

    def start(self, slots: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        """Uniform beliefs in ``slots`` (the start is unknown), whose episodes draw from
        ``rngs``."""

    def cells(self, coarse_cells: np.ndarray) -> np.ndarray:
        """(B, 2) cells of the coarse map as cells of :attr:`map`."""

    def predict(self, headings: np.ndarray, moved: np.ndarray) -> None:
        """The episodes ``moved`` (B,) took a move_forward along ``headings`` (B,)."""

    def correct(self, local_occupancy: np.ndarray, chosen: np.ndarray | None = None) -> None:
        """(B, n, n) local occupancy of the coarse map's scale, in the map frame, weighs every
        slot's belief, or only the ``chosen`` (B,) slots' (the grid filter's alone)."""

    def estimate(self, episode: int) -> tuple[int, int]:
        """The location estimate of ``episode``: a cell of :attr:`map`."""

    def restart(self, episodes: np.ndarray) -> None:
        """Start the given episodes' beliefs afresh from the last observation alone."""

    def belief(self) -> np.ndarray:
        """(B, H, W) the beliefs over the cells of :attr:`map`."""


class _BatchFilter(Protocol):
    """What :class:`_BatchFilterLocalizer` asks of its filter."""

    def reset_to_likelihood(self, episodes: np.ndarray) -> None: ...

    def belief(self) -> np.ndarray: ...


class _BatchFilterLocalizer:
    """What both localizers do alike, on their batched filter (``self.filter``): the episodes'
    generators (``self.rngs``, by slot), the estimate, a restart from the last likelihood, and
    the belief, copied from the Taichi side once per filter update (``predict`` and ``correct``
    clear ``self._belief``)."""

    rngs: list[np.random.Generator | None]
    filter: _BatchFilter
    _belief: np.ndarray | None

    def estimate(self, episode: int) -> tuple[int, int]:
        return most_probable_cell(self.belief()[episode], self._rng(episode))

    def restart(self, episodes: np.ndarray) -> None:
        self.filter.reset_to_likelihood(np.asarray(episodes, dtype=np.int64))
        self._belief = None

    def belief(self) -> np.ndarray:
        if self._belief is None:
            self._belief = self.filter.belief()
        return self._belief

    def _rng(self, slot: int | np.integer) -> np.random.Generator:
        rng = self.rngs[slot]
        assert rng is not None, f"slot {slot} runs no episode"
        return rng


class GridLocalizer(_BatchFilterLocalizer):
    """The modified discrete Bayes filter on a grid map, B beliefs per Taichi launch.

    CMN (``rescale_to=None, noisy=True``) keeps its belief directly on the coarse map and moves
    it with the "noisy" transition (eq. 1, p ~ U[0, 1] drawn at every forward step).
    ``rmn-matched`` (``rescale_to=forward step, noisy=False``) first rescales the coarse map to
    cells of one forward step with the privileged MPP, moves the belief deterministically (p = 1)
    and compares the observation, upsampled to the same scale, with the rescaled map. (The
    authors' RMN is handed an already rescaled map: ``noisy=False`` with the exact likelihood.)
    """

    filter: BatchBayesFilter

    def __init__(
        self,
        config: AgentConfig = AgentConfig(),
        rescale_to: float | None = None,
        noisy: bool = True,
        forward_step: float = EnvConfig.forward_step,
    ):
        """``forward_step`` [m] sets p with ``config.transition_p`` "step"."""
        self.config, self.rescale_to, self.noisy = config, rescale_to, noisy
        self.forward_step = forward_step

    def reset(self, coarse_map: OccupancyMap, batch: int) -> None:
        from cmn_taichi.runtime import ensure_taichi

        ensure_taichi()
        self.coarse_map, self.batch = coarse_map, batch
        self.rngs = [None] * batch
        self.map = coarse_map
        if self.rescale_to is not None:
            self.map = rescale_nearest(coarse_map, self.rescale_to)
        self.filter = self._filter_kind()(
            self.map.grid,
            batch,
            w_obs=self.config.w_obs,
            w_trans=self.config.w_trans,
            exact=self.config.likelihood == "exact",
        )
        self._belief: np.ndarray | None = None

    def _filter_kind(self) -> type:
        """The batched filter the beliefs live in (imported here: it needs Taichi)."""
        from cmn_taichi.filter.kernels import BatchBayesFilter

        return BatchBayesFilter

    def start(self, slots: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        for slot, rng in zip(slots, rngs, strict=True):
            self.rngs[slot] = rng
        self.filter.reset(np.asarray(slots, dtype=np.int64))
        self._belief = None

    def cells(self, coarse_cells: np.ndarray) -> np.ndarray:
        coarse_cells = np.asarray(coarse_cells, dtype=np.int64).reshape(-1, 2)
        if self.map is self.coarse_map:
            return coarse_cells
        # the rescaled cell under the coarse cell's centre may belong to an occupied neighbour
        x, y = self.coarse_map.spec.cell_to_world(coarse_cells[:, 0], coarse_cells[:, 1])
        return NearestFreeCell(self.map)(np.column_stack([x, y]))

    def predict(self, headings: np.ndarray, moved: np.ndarray) -> None:
        self.filter.predict(headings, self._transition_p(moved))
        self._belief = None

    def _transition_p(self, moved: np.ndarray) -> np.ndarray:
        """(B,) eq. 1's p of each episode, 0 where it did not move."""
        p = np.zeros(self.batch)
        if self.noisy and self.config.transition_p == "step":
            p[moved] = min(1.0, self.forward_step / self.map.spec.cell_size)
        else:
            for b in np.flatnonzero(moved):  # eq. 1's p, drawn anew at every step of each episode
                p[b] = self._rng(b).uniform(0.0, 1.0) if self.noisy else 1.0
        return p

    def bump(self, headings: np.ndarray, bumped: np.ndarray, free_ahead: float) -> None:
        """The episodes ``bumped`` (B,) took a move_forward along ``headings`` (B,) that was
        blocked: their beliefs weighed by the bump (:meth:`BatchBayesFilter.bump`)."""
        self.filter.bump(headings, bumped, free_ahead)
        self._belief = None

    def correct(self, local_occupancy: np.ndarray, chosen: np.ndarray | None = None) -> None:
        if self.map is not self.coarse_map:
            local_occupancy = self._upsampled(np.asarray(local_occupancy))
        self.filter.correct(local_occupancy, chosen)
        self._belief = None

    def _upsampled(self, local_occupancy: np.ndarray) -> np.ndarray:
        """(B, n, n) observed coarse cells -> (B, m, m) rescaled ones, each taking the observed
        cell under its centre (symmetric about the robot's cell, unlike OpenCV's nearest)."""
        n = local_occupancy.shape[-1]
        size = self._rescaled_observation_size(n)
        index = np.floor((np.arange(size) + 0.5) * n / size).astype(np.int64)
        return local_occupancy[:, index[:, None], index[None, :]]

    def _rescaled_observation_size(self, n: int) -> int:
        """n coarse cells span n * MPP metres: that many rescaled cells, made odd."""
        factor = self.coarse_map.spec.cell_size / self.map.spec.cell_size
        return 2 * int(round(n * factor / 2)) + 1


class HeadingLocalizer(GridLocalizer):
    """CMN for a robot that is not told its heading (``--heading unknown``; ours, beyond the
    paper): the modified discrete Bayes filter over (cell, heading), four times the states, on
    the coarse map (:class:`~cmn_taichi.filter.heading_kernels.HeadingBayesFilter`).

    A move_forward moves layer k along heading k by eq. 1 (one p for all four layers), a turn
    passes layer k's mass to layer k + 1 (left) or k - 1 (right), and the egocentric local
    occupancy is turned into the map frame by each layer's heading before eq. 2 weighs it. The
    estimate is the most probable (cell, heading); :meth:`belief` is the belief over cells
    alone (the layers added), as recorders and figures show it.
    """

    filter: HeadingBayesFilter  # type: ignore[assignment]

    def __init__(self, config: AgentConfig = AgentConfig(), forward_step=EnvConfig.forward_step):
        super().__init__(config, forward_step=forward_step)

    def reset(self, coarse_map: OccupancyMap, batch: int) -> None:
        super().reset(coarse_map, batch)
        self.headings = np.zeros(batch, dtype=np.int64)  # the last estimates' headings
        self._heading_belief: np.ndarray | None = None

    def _filter_kind(self) -> type:
        from cmn_taichi.filter.heading_kernels import HeadingBayesFilter

        return HeadingBayesFilter

    def predict(self, headings: np.ndarray | None, moved: np.ndarray) -> None:
        """The episodes ``moved`` took a move_forward (``headings`` are unknown: ignored)."""
        self.filter.predict(self._transition_p(moved))
        self._belief = self._heading_belief = None

    def turn(self, turns: np.ndarray) -> None:
        """(B,) the episodes' last turns: +1 turn_left, -1 turn_right, 0 none."""
        self.filter.turn(turns)
        self._belief = self._heading_belief = None

    def bump(self, headings: np.ndarray | None, bumped: np.ndarray, free_ahead: float) -> None:
        self.filter.bump(bumped, free_ahead)
        self._belief = self._heading_belief = None

    def correct(self, local_occupancy: np.ndarray, chosen: np.ndarray | None = None) -> None:
        """(B, n, n) local occupancy, *egocentric* (forward at the top): the robot cannot turn
        it into the map frame itself."""
        self.filter.correct(local_occupancy, chosen)
        self._belief = self._heading_belief = None

    def restart(self, episodes: np.ndarray) -> None:
        super().restart(episodes)
        self._heading_belief = None

    def estimate(self, episode: int) -> tuple[int, int]:
        """The most probable (cell, heading)'s cell, ties broken at random; its heading is
        kept in :attr:`headings`."""
        beliefs = self.heading_belief()[episode]
        flat = beliefs.ravel()
        best = np.flatnonzero(flat == flat.max())
        index = best[0] if best.size == 1 else self._rng(episode).choice(best)
        heading, row, col = np.unravel_index(index, beliefs.shape)
        self.headings[episode] = heading
        return int(row), int(col)

    def heading_belief(self) -> np.ndarray:
        """(B, 4, H, W): layer k the belief that the robot faces heading k."""
        if self._heading_belief is None:
            self._heading_belief = self.filter.belief()
        return self._heading_belief

    def belief(self) -> np.ndarray:
        if self._belief is None:
            self._belief = self.heading_belief().sum(axis=1)
        return self._belief


class ParticleLocalizer(_BatchFilterLocalizer):
    """Monte-Carlo Scale Estimation (Behzadian et al., IROS 2015): particles of a position and
    the map's local scale, B sets per Taichi launch (:mod:`cmn_taichi.filter.particle_kernels`).

    A move_forward moves each particle by the forward step over its own scale; the weights come
    from CMN's likelihood at the particle's cell; the belief is the particles' weight per cell
    and the estimate its most probable cell, as CMN's. Its map is the coarse map itself.
    """

    filter: BatchParticleFilter

    def __init__(
        self,
        config: MCSEConfig = MCSEConfig(),
        step: float = 0.15,
        w_obs: float = AgentConfig.w_obs,
        exact: bool = False,
    ):
        self.config, self.step, self.w_obs, self.exact = config, step, w_obs, exact

    def reset(self, coarse_map: OccupancyMap, batch: int) -> None:
        from cmn_taichi.runtime import ensure_taichi

        ensure_taichi()
        from cmn_taichi.filter.particle_kernels import BatchParticleFilter

        self.map = coarse_map
        self.rngs = [None] * batch
        self.filter = BatchParticleFilter(
            coarse_map.grid, batch, self.config, self.w_obs, self.exact
        )
        self._belief: np.ndarray | None = None

    def start(self, slots: np.ndarray, rngs: Sequence[np.random.Generator]) -> None:
        for slot, rng in zip(slots, rngs, strict=True):
            self.rngs[slot] = rng
        self.filter.reset(np.asarray(slots, dtype=np.int64), rngs)
        self._belief = None

    def cells(self, coarse_cells: np.ndarray) -> np.ndarray:
        return np.asarray(coarse_cells, dtype=np.int64).reshape(-1, 2)

    def predict(self, headings: np.ndarray, moved: np.ndarray) -> None:
        self.filter.predict(headings, moved, self.step)
        self._belief = None

    def correct(self, local_occupancy: np.ndarray, chosen: np.ndarray | None = None) -> None:
        if chosen is not None and not np.all(chosen):
            raise ValueError("the particle filter weighs every slot's particles at once")
        self.filter.correct(local_occupancy)
        self._belief = None


def most_probable_cell(belief: np.ndarray, rng: np.random.Generator) -> tuple[int, int]:
    """The (row, col) of a belief's largest value, ties broken at random (paper IV-D)."""
    flat = belief.ravel()
    best = np.flatnonzero(flat == flat.max())
    index = best[0] if best.size == 1 else rng.choice(best)
    row, col = np.unravel_index(index, belief.shape)
    return int(row), int(col)
