"""Typed defaults, with units, from the paper and the authors' code (see DESIGN.md's table)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from cmn_taichi.errors import CmnError

DEFAULT_MPPS = (0.3, 0.4, 0.5)  # coarse-map meters per pixel examined in the paper [m]
TASKS = ("CG", "CI", "HD")  # the paper's tasks (Table I)
IMAGE_TASKS = ("CI", "HD")  # the tasks whose local occupancy is predicted from the panorama
# how Task HD's drawings are drawn (cmn_taichi.maps.sketch_styles)
SKETCH_STYLES = ("thin", "filled", "pad")
HD_MPP = 0.3  # Task HD: a drawing is imported at cells of this size on average [m], and read
# by this MPP's local-occupancy model
MAX_GRID_CELLS = 100_000_000
"""The most cells a grid may hold (a metric map cut out of a mesh, a map file, a ROS map's
image): a 500 m square at 5 cm cells. Every array made of a grid is as large, so a bigger one is
refused before it is allocated."""
MIN_CELL_SIZE = 0.001
"""The finest cell of a map file [m]: a millimetre, finer than any SLAM map or floor plan; the
robot's radius in cells, and so every dilation by it, grows as the cells shrink."""


def option(default: Any, help: str, **cli: Any) -> Any:
    """A config field that a command-line option sets (``navigate`` and ``evaluate`` give one
    for each such field of EnvConfig and AgentConfig). ``help`` says what the field means: it
    is both the option's help and the field's documentation. ``cli`` holds how the option is
    spelt where that is not ``--field-name`` (``flag``; a bool's flag sets the opposite of its
    default), its ``choices``, or the ``bounds`` (low, high) of its number, with ``why`` the upper
    bound is where it is."""
    return field(default=default, metadata={"help": help, **cli})


@dataclass(frozen=True)
class RobotConfig:
    """The robot body (Habitat's default agent, which the authors used)."""

    radius: float = 0.1  # [m]
    height: float = 1.5  # [m]


@dataclass(frozen=True)
class NavigableConfig:
    """How navigable space is cut out of a house mesh.

    Obstacles are the geometry between ``obstacle_min_height`` above the floor and the robot's
    height, dilated by the robot's radius; navigable space is the largest connected free part of
    the floor.
    """

    cell_size: float = 0.05  # fine grid cell [m]
    obstacle_min_height: float = 0.1  # geometry lower than this above the floor is stepped over [m]
    floor_tolerance: float = 0.05  # an upward face within this of the floor height is floor [m]
    # [m]; None: the house's one floor (scene.navigable.storey_floors), refused with several
    floor_height: float | None = None
    robot: RobotConfig = RobotConfig()


COARSE_METHODS = ("point", "area")


@dataclass(frozen=True)
class CoarseMapConfig:
    """Coarse-grid maps (paper IV-A) of a house's metric map.

    ``point`` (the default) makes them as the authors did, with Habitat's
    ``pathfinder.get_topdown_view``: a cell is free exactly when navigable space is navigable at
    one sample point, the cell's centre; sample points lie MPP apart from ``anchor`` (default:
    the north-west corner of the navigable bounds). Point sampling loses thin walls and opens
    gaps: the map errors the paper is about.

    ``area`` is our variant: a cell is occupied when the occupied fraction of the area it covers
    exceeds ``occupancy_threshold``. The 0.25 default keeps every wall: in the metric map a wall
    is a band at least 0.3 m thick (a 0.1 m wall plus the robot's radius on both sides), so
    wherever the band falls, one of the cell rows it crosses is at least 0.15 / MPP occupied,
    which is 0.3 or more up to MPP 0.5; door openings (0.6 m and more) stay open.
    """

    method: str = "point"  # one of COARSE_METHODS
    occupancy_threshold: float = 0.25  # area method: occupied fraction above which occupied
    anchor: tuple[float, float] | None = None  # point method: world (x, y) of the first sample
    border_cells: int = 1  # occupied border around the map [cells]

    def __post_init__(self) -> None:
        if self.method not in COARSE_METHODS:
            raise CmnError(
                f"unknown coarse-map method {self.method!r}; use {' or '.join(COARSE_METHODS)}"
            )
        if not 0.0 <= self.occupancy_threshold < 1.0:
            raise CmnError(f"the threshold must lie in [0, 1), got {self.occupancy_threshold}")


SPL_REFERENCES = ("actions", "geodesic")
ACTUATION_NOISES = ("none", "locobot", "locobot-lite")  # the models of cmn_taichi.sim.actuation
HEADINGS = ("known", "unknown")
CROP_AT = ("sample", "nearest-free")
CELL_OFFSETS = ("sample", "authors")
MAX_TREE_DEPTH = 8  # 3^8 = 6,561 leaves scored per step and episode
MAX_HORIZON = 100_000  # [steps]: 15 km of forward steps, more than any building asks
HORIZON_SCALE = 13.0
"""The steps a scaled horizon allows per forward step of the trip (``--max-steps scaled``):
the paper's 500 steps over the 37 forward steps (5.6 m) of the median geodesic distance of our
test houses' episodes (Task CG, MPP 0.3 / 0.4 / 0.5, 2,700 episodes, seed 0; houses built to the
dimensions of real homes). A trip through a building then gets the allowance per metre that the
paper's typical trip through a home gets, and never less than the paper's horizon."""
# counts bounded where they are given (an option, a spec), so that a mistyped one fails at once
MAX_SEED = 2**32 - 1  # as NumPy's and torch's own
MAX_SAMPLES = 1_000_000  # a million panoramas take 77 GB to train on
MAX_THREADS = 1024
# navigate's episodes: the first one's index (an evaluation's episodes per house and MPP, at most)
MAX_FIRST = 100_000
TYPICAL_EPISODE = 1
"""The episode ``navigate`` shows with no options: the first of seed 0 on test_00 (Task CI, CMN,
MPP 0.3) whose step count lies in the middle half of the first 24 episodes' (their quartiles 86
and 184 steps; episode 0 takes 494, episode 1 138). Episode 0, the long one whose belief is
misled for 130 steps, stays the README's example of a hard episode."""


@dataclass(frozen=True)
class EnvConfig:
    """Episode rules (paper V-A; goal radius from the authors' code)."""

    forward_step: float = 0.15  # move_forward [m]
    goal_radius: float = 0.4  # success within this distance of the goal after a step [m]
    horizon: int = 500  # [steps]; the least one, with a horizon_scale
    # > 0: each episode's horizon grows with its trip, max(horizon, ceil(horizon_scale * its
    # geodesic distance / forward_step)), at most MAX_HORIZON; 0: the fixed horizon (the paper's)
    horizon_scale: float = 0.0
    # episodes drawn only where the start's geodesic distance to the goal lies in [min, max] [m]
    # (as PointNav sets split easy, medium and hard); None: any distance (the paper's)
    geodesic_range: tuple[float, float] | None = None
    sliding: bool = option(
        True,
        "blocked forward steps stop where they are (default: they slide along the obstacle, as "
        "Habitat's agents' do)",
        flag="--no-sliding",
    )
    grid_observation_size: int = 3  # Task CG: n x n coarse cells around the robot [cells]
    max_sampling_tries: int = 10_000  # start/goal draws before episode sampling gives up
    spl_reference: str = option(
        "actions",
        "l of SPL: actions, 0.15 m per forward action of a greedy geodesic follower, as the "
        "authors measured it; geodesic, the geodesic distance (kept in every record either way)",
        choices=SPL_REFERENCES,
    )
    crop_at: str = option(
        "sample",
        "Task CG's crop, and the goal's cell: around the robot's cell (sample), or around the "
        "free cell nearest to it where that cell is occupied, as the authors' code",
        choices=CROP_AT,
    )
    cell_offset: str = option(
        "sample",
        "the robot's cell: the nearest sample point's, or the authors' code's "
        "floor((x - min) / MPP) + 2 with its border, half a cell south-east",
        choices=CELL_OFFSETS,
    )
    # Beyond the paper, a real robot's terms (off by default: the paper's protocol)
    actuation_noise: str = option(
        "none",
        "each action's true motion drawn from habitat-sim's PyRobot noise model of the LoCoBot "
        "or LoCoBot-Lite (ILQR controller; cmn_taichi.sim.actuation), or none, the paper's "
        "exact 0.15 m and 90 degrees",
        choices=ACTUATION_NOISES,
    )
    actuation_noise_scale: float = option(
        1.0,
        "multiplier of the actuation noise, habitat-sim's noise_multiplier",
        bounds=(0.0, 100.0),
    )
    compass: bool = option(
        False,
        "with actuation noise: the robot observes its true heading's nearest quarter (default: "
        "the heading it intended, its turns counted)",
    )
    heading: str = option(
        "known",
        "unknown: the robot is not told its heading (no heading observation); CMN's belief is "
        "then over cell and heading",
        choices=HEADINGS,
    )

    def __post_init__(self) -> None:
        if not (isinstance(self.horizon, int) and 1 <= self.horizon <= MAX_HORIZON):
            raise CmnError(f"the horizon must be 1 to {MAX_HORIZON:,} steps, got {self.horizon!r}")
        if not (np.isfinite(self.horizon_scale) and 0 <= self.horizon_scale <= 1000):
            raise CmnError(
                f"the horizon scale must be 0 (a fixed horizon) to 1000 steps per forward step "
                f"of the trip, got {self.horizon_scale!r}"
            )
        if self.geodesic_range is not None:
            try:  # a list, as JSON gives it, is kept as a tuple
                low, high = (float(v) for v in self.geodesic_range)
            except (TypeError, ValueError):
                raise CmnError(
                    f"the geodesic range must be two distances MIN, MAX [m], got "
                    f"{self.geodesic_range!r}"
                ) from None
            object.__setattr__(self, "geodesic_range", (low, high))
            if not (np.isfinite(low) and np.isfinite(high) and 0 <= low < high):
                raise CmnError(
                    f"the geodesic range must be MIN < MAX, both finite and >= 0 [m], got "
                    f"{low:g}, {high:g}"
                )
        if self.actuation_noise not in ACTUATION_NOISES:
            raise CmnError(
                f"unknown actuation noise {self.actuation_noise!r}; use "
                f"{', '.join(ACTUATION_NOISES)}"
            )
        if not (np.isfinite(self.actuation_noise_scale) and self.actuation_noise_scale >= 0):
            raise CmnError(
                f"the actuation noise scale must be finite and >= 0, got "
                f"{self.actuation_noise_scale}"
            )
        if self.actuation_noise == "none" and self.actuation_noise_scale != 1.0:
            raise CmnError("an actuation noise scale scales a noise model; give actuation noise")
        if self.heading not in HEADINGS:
            raise CmnError(f"unknown heading {self.heading!r}; use known or unknown")
        if self.compass and self.actuation_noise == "none":
            raise CmnError(
                "a compass corrects a heading that actuation noise turned; give actuation noise"
            )
        if self.compass and self.heading == "unknown":
            raise CmnError("a compass tells the heading; it cannot be unknown as well")
        if self.spl_reference not in SPL_REFERENCES:
            raise CmnError(f"unknown SPL reference {self.spl_reference!r}; use actions or geodesic")
        if self.crop_at not in CROP_AT:
            raise CmnError(f"unknown crop placement {self.crop_at!r}; use {' or '.join(CROP_AT)}")
        if self.cell_offset not in CELL_OFFSETS:
            raise CmnError(f"unknown cell offset {self.cell_offset!r}; use sample or authors")

    def episode_horizon(self, geodesic_distance: float) -> int:
        """The horizon of an episode whose start lies ``geodesic_distance`` [m] from its goal:
        ``horizon``, or with a ``horizon_scale``, the larger of it and the scaled trip."""
        if self.horizon_scale == 0:
            return self.horizon
        trip = self.horizon_scale * geodesic_distance / self.forward_step
        return int(min(MAX_HORIZON, max(self.horizon, math.ceil(round(trip, 6)))))


@dataclass(frozen=True)
class PanoramaCamera:
    """Intrinsics of the four views of the panorama (paper V-A) and where they sit.

    Attributes:
        width: pixels per row of each view.
        height: pixel rows of each view.
        fov_deg: horizontal field of view [deg] (the vertical one follows from square pixels).
        camera_height: height of the optical centres above the floor [m] (authors' code).
    """

    width: int = 80
    height: int = 80
    fov_deg: float = 90.0
    camera_height: float = 0.25

    def __post_init__(self) -> None:
        if self.width < 1 or self.height < 1:
            raise CmnError(f"image size must be positive, got {self.width} x {self.height}")
        if not 0.0 < self.fov_deg < 180.0:
            raise CmnError(f"field of view must be in (0, 180) degrees, got {self.fov_deg}")

    @property
    def half_extent(self) -> tuple[float, float]:
        """(horizontal, vertical) tangent of the half field of view."""
        tan_x = float(np.tan(np.radians(self.fov_deg) / 2.0))
        return tan_x, tan_x * self.height / self.width


@dataclass(frozen=True)
class Lighting:
    """Headlight shading: ``colour * min(ambient + diffuse * |n . d|, 1)``.

    Attributes:
        ambient: light reaching every surface, in [0, 1].
        diffuse: light from the camera, scaled by the cosine of the incidence angle.
    """

    ambient: float = 0.35
    diffuse: float = 0.65


LIKELIHOODS = ("soft", "exact")
TRANSITION_PS = ("uniform", "step")


@dataclass(frozen=True)
class AgentConfig:
    """The navigators' parameters (paper IV-C, IV-D; weights from the authors' code)."""

    w_obs: float = 2.0  # weight of the measurement log-likelihood in eq. 3
    w_trans: float = 1.0  # weight of the predictive log-belief in eq. 3
    tree_depth: int = option(
        2,
        "k of the lookahead tree (3^k leaves per step)",
        bounds=(1, MAX_TREE_DEPTH),
        why=f"3^k leaves per step, {3**MAX_TREE_DEPTH:,} at k = {MAX_TREE_DEPTH}",
    )
    likelihood: str = option(
        "soft",
        "CMN's measurement model: soft, the paper's eq. 2; exact, the authors' grid-observation "
        "score (1.01 for an exact match, 0.01 otherwise)",
        choices=LIKELIHOODS,
    )
    transition_p: str = option(
        "uniform",
        "CMN's p of eq. 1: uniform, drawn U[0, 1] at every forward step as the paper's; step, "
        "the share of a cell one forward step covers (0.15 / MPP), a test of whether CMN's mean "
        "move of half a cell is what costs it at large cells",
        choices=TRANSITION_PS,
    )
    path_connectivity: int = option(
        8, "moves of the heuristic path: 4, as the authors' Dijkstra, or 8", choices=(4, 8)
    )
    lagged_update: bool = option(
        False,
        "weigh the belief, moved by the last action, by the observation from before it, as the "
        "authors' code does, which chooses its first action from the uniform belief (default: "
        "the observation after it)",
    )

    def __post_init__(self) -> None:
        if not 1 <= self.tree_depth <= MAX_TREE_DEPTH:
            raise CmnError(
                f"the tree depth must be 1 to {MAX_TREE_DEPTH} (3^k leaves per step), got "
                f"{self.tree_depth!r}"
            )
        if self.likelihood not in LIKELIHOODS:
            raise CmnError(f"unknown likelihood {self.likelihood!r}; use soft or exact")
        if self.transition_p not in TRANSITION_PS:
            raise CmnError(f"unknown transition p {self.transition_p!r}; use uniform or step")
        if self.path_connectivity not in (4, 8):
            raise CmnError(f"path connectivity is 4 or 8, not {self.path_connectivity}")


@dataclass(frozen=True)
class MCSEConfig:
    """Monte-Carlo Scale Estimation (Behzadian et al., IROS 2015), our particle-filter baseline.

    No public code exists, so every value is ours; ``scripts/sweep_mcse.py`` sweeps the
    particle count and the scale walk on the validation houses. A particle is a position on
    the map [cells] and the map's local scale s [m per cell]; the heading is the robot's own
    (observed, as CMN takes it). A move_forward moves a particle by the step over its s.

    Attributes:
        particles: per episode. 4,000 is 6 to 17 per free cell of a test house's map at MPP
            0.3 (235-651 free cells), so that every cell starts with particles of several
            scales.
        scale_range: the prior of s, log-uniform [m per cell]. The robot is not told the MPP:
            0.2-0.8 holds the paper's 0.3-0.5 and a drawing's local scales (tens of percent
            off its mean) with margin; s is clipped to it as it drifts.
        scale_walk: standard deviation of log s per forward step. A drawing's scale changes
            from room to room (tens of percent over the 10-30 steps a room takes); 0.02 lets
            it drift about 10 % over 25 steps.
        along_noise: relative standard deviation of a step's length: diversity between
            particles of one scale (the robot's own steps are exact, 0.15 m).
        lateral_noise: standard deviation across the step [cells]: a tenth of a cell keeps
            particles spread within the cell they move through.
        resample_below: resample (low variance) when the effective sample size falls below
            this fraction of the particles, the usual one half.

    The exponent of the likelihood in a particle's weight is CMN's own w_obs
    (:attr:`AgentConfig.w_obs`, eq. 3), so that both trust an observation equally.
    """

    particles: int = 4000
    scale_range: tuple[float, float] = (0.2, 0.8)  # [m per cell]
    scale_walk: float = 0.02  # std of log s per forward step
    along_noise: float = 0.1  # relative std of the step length
    lateral_noise: float = 0.1  # [cells]
    resample_below: float = 0.5  # of the particle count

    def __post_init__(self) -> None:
        low, high = self.scale_range
        if self.particles < 1:
            raise CmnError(f"MCSE needs at least one particle, got {self.particles}")
        if not 0.0 < low <= high:
            raise CmnError(f"the scale range must satisfy 0 < low <= high, got {low}, {high}")
        if min(self.scale_walk, self.along_noise, self.lateral_noise) < 0.0:
            raise CmnError("MCSE's noise levels must not be negative")
        if not 0.0 <= self.resample_below <= 1.0:
            raise CmnError(f"resample_below must lie in [0, 1], got {self.resample_below}")


@dataclass(frozen=True)
class BumpConfig:
    """``cmn-bump``: CMN told by its bump sensor when a forward step was blocked (ours, beyond
    the paper). A blocked step moves no belief, and weighs it by how likely the bump is from
    each cell: a step from a cell whose next cell along the heading is free is rarely blocked.

    Attributes:
        free_ahead: P(blocked | next cell free) / P(blocked | next cell occupied) at the coarse
            maps' MPP [m], as (MPP, ratio) pairs, linearly interpolated between them and held
            beyond. Measured by ``scripts/bump_statistics.py`` on the 33 training houses
            (20,000 uniformly drawn poses per house and MPP, one forward step each with the
            simulator's sliding motion): blocked 0.13 %, 0.48 %, 0.75 % of steps with the
            next cell free against 22.0 %, 16.1 %, 13.2 % with it occupied, at MPP 0.3, 0.4,
            0.5.
    """

    free_ahead: tuple[tuple[float, float], ...] = ((0.3, 0.0060), (0.4, 0.0296), (0.5, 0.0567))

    def free_ahead_at(self, mpp: float) -> float:
        """The ratio at a map of ``mpp`` [m per cell]."""
        mpps, ratios = zip(*sorted(self.free_ahead), strict=True)
        return float(np.interp(mpp, mpps, ratios))


PROTOCOLS = ("ours", "authors-code")


@dataclass(frozen=True)
class RunConfig:
    """Everything a run of a method is configured by besides its house, task and map: the
    episode rules, the navigators' parameters and each method's own (MCSE's, cmn-bump's)."""

    env: EnvConfig = EnvConfig()
    agent: AgentConfig = AgentConfig()
    mcse: MCSEConfig = MCSEConfig()
    bump: BumpConfig = BumpConfig()

    def with_protocol(self, protocol: str) -> RunConfig:
        """This config under a protocol (one of :data:`PROTOCOLS`): "ours" leaves it as it is;
        "authors-code" takes the authors' code's four choices that ours differ from (Task CG's
        crop at the nearest free cell, their cell offset, a 4-connected heuristic path, the
        lagged update)."""
        if protocol not in PROTOCOLS:
            raise CmnError(f"unknown protocol {protocol!r}; use {' or '.join(PROTOCOLS)}")
        if protocol == "ours":
            return self
        env = replace(self.env, crop_at="nearest-free", cell_offset="authors")
        agent = replace(self.agent, path_connectivity=4, lagged_update=True)
        return replace(self, env=env, agent=agent)


@dataclass(frozen=True)
class TrainConfig:
    """How a predictor is trained. The authors used Adam at lr 1e-4 (a pretrained ResNet-18),
    weight decay 1e-7, batch 32; a network trained from scratch learns faster at 1e-3."""

    epochs: int = 6
    batch_size: int = 32
    lr: float = 1e-3
    weight_decay: float = 1e-7
    flip: bool = True
    seed: int = 0


@dataclass(frozen=True)
class EvaluationConfig:
    """How many episodes an evaluation runs (paper V-B)."""

    episodes: int = 50  # per house and MPP
    seed: int = 0
