"""Agents: CMN localises on a worked map, RMN's rescaling, and whole batches on a bundled house."""

import numpy as np
import pytest

from cmn_taichi.actions import EAST, map_to_egocentric
from cmn_taichi.agents.localizer import GridLocalizer
from cmn_taichi.evaluation.methods import make_agent
from cmn_taichi.grid import GridSpec
from cmn_taichi.maps.coarse import OccupancyMap
from cmn_taichi.maps.rescale import rescale_bilinear, rescale_nearest

# a corridor: its ends look different from everything else, its middle cells look alike
MAP = np.array(
    [
        [1, 1, 1, 1, 1, 1, 1],
        [1, 0, 0, 0, 0, 0, 1],
        [1, 0, 1, 1, 1, 0, 1],
        [1, 0, 1, 1, 1, 1, 1],
        [1, 1, 1, 1, 1, 1, 1],
    ],
    dtype=np.uint8,
)


def _start(localizer, occupancy, seed=0):
    """One slot on ``occupancy``, its episode begun, drawing from ``seed``'s generator."""
    localizer.reset(occupancy, 1)
    localizer.start(np.array([0]), [np.random.default_rng(seed)])


def _observation(cell, heading):
    padded = np.pad(MAP, 1, constant_values=1)
    crop = padded[cell[0] : cell[0] + 3, cell[1] : cell[1] + 3]
    return {"heading": np.array([heading]), "grid": map_to_egocentric(crop, heading)[None]}


def test_cmn_localises_while_moving_along_a_corridor(taichi_cpu):
    occupancy = OccupancyMap(MAP, GridSpec(0.0, 1.5, 0.3, *MAP.shape))
    agent = make_agent("cmn")
    agent.reset(occupancy, 1)
    agent.start(np.array([0]), np.array([(2, 5)]), [np.random.default_rng(0)])
    active = np.array([True])
    agent.act(_observation((1, 1), EAST), active)  # the start is unknown to the agent
    assert tuple(agent.state().estimates[0]) == (1, 1)  # ... but its neighbourhood is unique
    for col in range(2, 6):
        agent.last_actions[:] = 0  # the robot moved forward one cell, east
        agent.act(_observation((1, col), EAST), active)
        if col < 5:  # a middle cell: the belief spreads along the corridor
            assert agent.state().belief[0][1, 2:5].min() > 0
    # the belief lags behind (p ~ U[0, 1]); moving on against the east wall, the mass piles up
    # where it faces the wall, and the corner's own neighbourhood confirms it
    for _ in range(6):
        agent.last_actions[:] = 0
        agent.act(_observation((1, 5), EAST), active)
    state = agent.state()
    assert tuple(state.estimates[0]) == (1, 5)
    belief = state.belief[0]
    assert belief[1, 5] == belief.max() and belief[MAP == 1].sum() == 0


def test_rmn_matched_rescales_to_cells_of_one_step(taichi_cpu):
    occupancy = OccupancyMap(MAP, GridSpec(0.0, 1.5, 0.3, *MAP.shape))
    rescaled = rescale_nearest(occupancy, cell_size=0.15)
    assert rescaled.grid.shape == (10, 14)
    np.testing.assert_array_equal(rescaled.grid, np.kron(MAP, np.ones((2, 2), np.uint8)))
    assert rescaled.spec.cell_size == pytest.approx(0.15)
    localizer = GridLocalizer(rescale_to=0.15, noisy=False)
    _start(localizer, occupancy)
    goal = tuple(localizer.cells(np.array([(2, 5)]))[0])
    assert goal in {(4, 10), (4, 11), (5, 10), (5, 11)} and rescaled.grid[goal] == 0
    for mpp, size in ((0.3, 7), (0.4, 9), (0.5, 11)):
        localizer.coarse_map = OccupancyMap(MAP, GridSpec(0.0, 1.5, mpp, *MAP.shape))
        assert localizer._rescaled_observation_size(3) == size


def test_rmn_matched_upsamples_each_observed_cell_to_the_rescaled_cells_under_it(taichi_cpu):
    from cmn_taichi.filter.bayes import corrected_belief, measurement_likelihood, uniform_belief

    occupancy = OccupancyMap(MAP, GridSpec(0.0, 1.5, 0.3, *MAP.shape))
    localizer = GridLocalizer(rescale_to=0.15, noisy=False)
    _start(localizer, occupancy)
    observed = np.array([[1, 0, 0], [0, 0, 1], [0, 1, 1]], np.uint8)
    localizer.correct(observed[None])
    # 3 cells of 0.3 m are 6 of 0.15 m, made odd: 7; the centre of rescaled cell i lies at
    # (i + 0.5) * 3 / 7 coarse cells: 0.21, 0.64, 1.07, 1.5, 1.93, 2.36, 2.79
    index = [0, 0, 1, 1, 1, 2, 2]
    upsampled = observed[np.ix_(index, index)]
    rescaled = rescale_nearest(occupancy, 0.15).grid
    expected = corrected_belief(
        uniform_belief(rescaled), measurement_likelihood(upsampled, rescaled)
    )
    np.testing.assert_allclose(localizer.belief()[0], expected, atol=1e-6)


@pytest.mark.parametrize("method", ["cmn", "rmn", "rmn-matched"])
def test_a_forward_step_moves_the_belief_with_the_method_s_p(taichi_cpu, method):
    """After a move the belief is eq. 1 (the NumPy reference) of the one before: with p = 1 for
    RMN (deterministic, the whole belief shifts by one cell), and with CMN's p drawn from U[0, 1]
    by the agent's generator (here its first draw)."""
    from cmn_taichi.filter.bayes import predictive_belief

    p = np.random.default_rng(0).uniform(0.0, 1.0) if method == "cmn" else 1.0
    agent = make_agent(method)
    localizer = agent.localizer
    occupancy = OccupancyMap(MAP, GridSpec(0.0, 1.5, 0.3, *MAP.shape))
    if method == "rmn":
        occupancy = rescale_bilinear(occupancy, 0.15)
    _start(localizer, occupancy)
    before = localizer.belief()[0].astype(np.float64)
    localizer.predict(np.array([EAST]), np.array([True]))
    expected = predictive_belief(before, localizer.map.grid, EAST, p)
    np.testing.assert_allclose(localizer.belief()[0], expected, atol=1e-7)
    assert not np.allclose(expected, before)


def test_cmn_weighs_observation_and_prediction_as_the_authors(taichi_cpu):
    """w_obs = 2, w_trans = 1 (the authors' code): two corrections in a row by default equal
    eq. 3 with those weights written out (the NumPy reference)."""
    from cmn_taichi.filter.bayes import corrected_belief, measurement_likelihood, uniform_belief

    occupancy = OccupancyMap(MAP, GridSpec(0.0, 1.5, 0.3, *MAP.shape))
    localizer = make_agent("cmn").localizer
    _start(localizer, occupancy)
    belief = uniform_belief(MAP)
    for observed in ([[1, 1, 1], [1, 0, 0], [1, 0, 1]], [[1, 1, 1], [0, 0, 0], [1, 1, 1]]):
        observed = np.array(observed, np.uint8)
        localizer.correct(observed[None])
        likelihood = measurement_likelihood(observed, MAP)
        belief = corrected_belief(belief, likelihood, w_obs=2.0, w_trans=1.0)
    np.testing.assert_allclose(localizer.belief()[0], belief, atol=1e-6)


class _EstimateAt:
    """A localizer whose estimate is given: to drive the navigator's rules directly."""

    def __init__(self, estimates):
        self.estimates, self.restarted = estimates, []

    def reset(self, coarse_map, batch):
        self.map = coarse_map

    def start(self, slots, rngs):
        pass

    def cells(self, coarse_cells):
        return np.asarray(coarse_cells)

    def predict(self, headings, moved):
        pass

    def correct(self, local_occupancy):
        pass

    def estimate(self, episode):
        return self.estimates[episode]

    def restart(self, episodes):
        self.restarted.append(sorted(np.asarray(episodes).tolist()))

    def belief(self):
        return np.zeros((len(self.estimates), *self.map.grid.shape))


def test_an_estimate_at_the_goal_restarts_only_that_belief():
    from cmn_taichi.actions import ACTIONS, MOVE_FORWARD
    from cmn_taichi.agents.navigator import Navigator

    occupancy = OccupancyMap(MAP, GridSpec(0.0, 1.5, 0.3, *MAP.shape))
    goal = (1, 5)
    localizer = _EstimateAt([goal, (1, 1)])  # episode 0 believes it is at the goal
    navigator = Navigator(lambda observations, active: observations["grid"], localizer)
    navigator.reset(occupancy, 2)
    navigator.start(
        np.arange(2), np.array([goal, goal]), [np.random.default_rng(b) for b in (0, 1)]
    )
    observations = {"heading": np.array([EAST, EAST]), "grid": np.zeros((2, 3, 3), np.uint8)}
    lost = [int(navigator.act(observations, np.array([True, True]))[0]) for _ in range(6)]
    assert localizer.restarted == [[0]] * 6
    # the lost robot's action: a uniform draw from its own episode's stream (the authors'
    # np.random.choice), the same draws a generator of the episode's seed makes
    stream = np.random.default_rng(0)
    assert lost == [int(stream.choice(ACTIONS)) for _ in range(6)]
    assert len(set(lost)) > 1
    localizer.estimates = [(1, 2), (1, 3)]
    actions = navigator.act(observations, np.array([True, True]))
    assert localizer.restarted[-1] == [] and actions[1] == MOVE_FORWARD  # east along the corridor


def test_the_authors_rmn_map_is_bilinear_and_occupied_from_0_8():
    # a 0.3 m map, 4 x 4 inside its border; halved cells: each coarse cell becomes 2 x 2
    grid = np.ones((6, 6), np.uint8)
    grid[1:5, 1:5] = [[0, 0, 0, 0], [0, 1, 1, 0], [0, 1, 0, 0], [0, 0, 0, 0]]
    occupancy = OccupancyMap(grid, GridSpec(-0.3, 1.5, 0.3, 6, 6))
    rescaled = rescale_bilinear(occupancy, 0.15)
    assert rescaled.grid.shape == (10, 10) and rescaled.spec.cell_size == pytest.approx(0.15)
    # the interior keeps its extent: its first rescaled cell starts where the coarse one did
    assert rescaled.spec.origin_x + 0.15 == pytest.approx(0.0)
    assert rescaled.spec.origin_y - 0.15 == pytest.approx(1.2)
    inside = rescaled.grid[1:-1, 1:-1]
    # bilinear weights at half-cell offsets are 1/4 and 3/4 (scikit-image's, pixel centres aligned):
    # an output cell is occupied where at least 0.8 of its neighbourhood is, so the block of
    # three occupied coarse cells keeps only the cells nearest its occupied corner
    interior = grid[1:-1, 1:-1].astype(float)

    def at(i: int, j: int) -> float:  # scikit-image reflects past the edges: -1 -> 1, 4 -> 2
        mirror = [1, 0, 1, 2, 3, 2]
        return interior[mirror[i + 1], mirror[j + 1]]

    expected = np.zeros((8, 8), np.uint8)
    for r in range(8):
        for c in range(8):
            y, x = (r + 0.5) / 2 - 0.5, (c + 0.5) / 2 - 0.5  # input coordinates of the centre
            y0, x0 = int(np.floor(y)), int(np.floor(x))
            wy, wx = y - y0, x - x0
            value = (
                (1 - wy) * (1 - wx) * at(y0, x0)
                + (1 - wy) * wx * at(y0, x0 + 1)
                + wy * (1 - wx) * at(y0 + 1, x0)
                + wy * wx * at(y0 + 1, x0 + 1)
            )
            expected[r, c] = value >= 0.8
    np.testing.assert_array_equal(inside, expected)
    assert inside.sum() < 4 * 3  # biased to free: fewer than the 12 cells of three coarse ones
    assert rescaled.grid[0].all() and rescaled.grid[:, -1].all()


def test_the_authors_rmn_map_is_scikit_image_s_resize_to_the_topdown_shape():
    skimage = pytest.importorskip("skimage.transform")
    from cmn_taichi.maps.rescale import topdown_shape

    rng = np.random.default_rng(3)
    grid = np.ones((13, 15), np.uint8)
    grid[1:-1, 1:-1] = rng.random((11, 13)) < 0.35
    occupancy = OccupancyMap(grid, GridSpec(-0.4, 4.8, 0.4, *grid.shape))
    # Habitat sizes a top-down map by truncating each extent over the cell size: 4.35 m / 0.15
    bounds = (0.0, 5.1, 0.2, 4.55)
    assert topdown_shape(bounds, 0.15) == (29, 34)
    rescaled = rescale_bilinear(occupancy, 0.15, topdown_shape(bounds, 0.15))
    resized = skimage.resize(grid[1:-1, 1:-1].astype(np.float64), (29, 34), order=1)
    np.testing.assert_array_equal(rescaled.grid[1:-1, 1:-1], (resized >= 0.8).astype(np.uint8))
    assert rescaled.grid.shape == (31, 36) and rescaled.spec.cell_size == pytest.approx(0.15)
    # cells of 0.15 m from the interior's north-west corner, as the authors index them
    assert rescaled.spec.origin_x + 0.15 == pytest.approx(0.0)
    assert rescaled.spec.origin_y - 0.15 == pytest.approx(4.4)


def test_unknown_method():
    from cmn_taichi.errors import CmnError

    with pytest.raises(CmnError, match="unknown method"):
        make_agent("slam")


def test_batches_on_a_bundled_house_repeat_and_beat_random(taichi_cpu):
    """CMN, MCSE and RND on eight episodes of a bundled house: the same seed gives the same
    episodes, step for step, and the localizing methods reach the goals RND does not."""
    from gymnasium.vector import AutoresetMode

    from cmn_taichi.evaluation.runner import run_episodes
    from cmn_taichi.evaluation.seeds import agent_streams, episode_seed
    from cmn_taichi.sim.episodes import EpisodeSampler
    from cmn_taichi.sim.vector_env import CoarseMapNavVectorEnv
    from cmn_taichi.sim.world import load_world

    world = load_world("test_00")
    coarse_map = world.coarse_map(0.3)
    sampler = EpisodeSampler(world, coarse_map)
    episodes = sampler.sample_many(8, np.random.default_rng(episode_seed(0, "test_00", 0.3)))
    again = sampler.sample_many(8, np.random.default_rng(episode_seed(0, "test_00", 0.3)))
    assert episodes == again
    env = CoarseMapNavVectorEnv(8, world, mpp=0.3, autoreset_mode=AutoresetMode.DISABLED)

    def run(method, seed):
        rngs = agent_streams(seed, "test_00", 0.3, method, range(8))
        results = run_episodes(env, episodes, make_agent(method), rngs)
        return [(r.success, r.steps, r.path_length, r.spl) for r in results]

    cmn = run("cmn", 1)
    assert cmn == run("cmn", 1)  # the same seed gives the same episodes, step for step
    rnd = run("rnd", 1)
    # what CMN achieves: 8 of 8 and a mean SPL of 0.73-0.90 in all 18 runs of episode seeds
    # 0-2 x agent seeds 1-6 (this one: 0.87); a crop turned the wrong way for one heading
    # gave 6 of 8 and SPL 0.46
    assert sum(r[0] for r in cmn) == 8
    assert np.mean([r[3] for r in cmn]) >= 0.7
    assert sum(r[0] for r in rnd) <= 2
    # MCSE, the same way: 7 or 8 of 8 and a mean SPL of 0.76-0.88 over episode seeds 0-2 x
    # agent seeds 1-2 (this one: 8, 0.88)
    mcse = run("mcse", 1)
    assert mcse == run("mcse", 1)
    assert sum(r[0] for r in mcse) >= 7
    assert np.mean([r[3] for r in mcse]) >= 0.6


def test_rmn_matched_places_every_goal_on_a_free_rescaled_cell(taichi_cpu):
    # at MPP 0.4 a coarse cell is 2.67 rescaled cells: its centre can fall on a neighbour's
    rng = np.random.default_rng(2)
    grid = (rng.random((15, 19)) < 0.35).astype(np.uint8)
    grid[0, :] = grid[-1, :] = grid[:, 0] = grid[:, -1] = 1
    occupancy = OccupancyMap(grid, GridSpec(0.0, 6.0, 0.4, *grid.shape))
    localizer = GridLocalizer(rescale_to=0.15, noisy=False)
    _start(localizer, occupancy)
    free = np.argwhere(grid == 0)
    cells = localizer.cells(free)
    assert (localizer.map.grid[cells[:, 0], cells[:, 1]] == 0).all()
    centres = np.column_stack(occupancy.spec.cell_to_world(free[:, 0], free[:, 1]))
    placed = np.column_stack(localizer.map.spec.cell_to_world(cells[:, 0], cells[:, 1]))
    assert np.hypot(*(placed - centres).T).max() < 0.4  # within a coarse cell of the goal
    # square cells of 0.15 m: every rescaled cell holds the coarse value at its centre, in both
    # directions (15 x 19 cells of 0.4 m are 40 x 50.7 cells of 0.15 m: no common factor)
    fine = localizer.map
    assert fine.spec.cell_size == pytest.approx(0.15)
    r, c = np.indices(fine.grid.shape)
    rows, cols = occupancy.spec.world_to_cell(*fine.spec.cell_to_world(r, c))
    expected = grid[np.clip(rows, 0, 14), np.clip(cols, 0, 18)]
    np.testing.assert_array_equal(fine.grid, expected)


def test_the_lagged_update_weighs_by_the_observation_from_before_the_action(taichi_cpu):
    """The authors' order (--lagged-update): the first action comes from the uniform belief,
    nothing weighed; at the next step the belief, moved by that action (a turn: it stays), is
    weighed by the first observation, and by it alone (the NumPy reference's eq. 3). Without
    the lag, both observations weigh it."""
    from cmn_taichi.actions import TURN_LEFT
    from cmn_taichi.config import AgentConfig, RunConfig
    from cmn_taichi.filter.bayes import corrected_belief, measurement_likelihood, uniform_belief

    occupancy = OccupancyMap(MAP, GridSpec(0.0, 1.5, 0.3, *MAP.shape))
    first, second = _observation((1, 1), EAST), _observation((1, 3), EAST)
    beliefs = {}
    for lagged in (True, False):
        agent = make_agent("cmn", RunConfig(agent=AgentConfig(lagged_update=lagged)))
        agent.reset(occupancy, 1)
        agent.start(np.array([0]), np.array([(2, 5)]), [np.random.default_rng(0)])
        active = np.array([True])
        agent.act(first, active)
        if lagged:
            np.testing.assert_allclose(agent.state().belief[0], uniform_belief(MAP), atol=1e-7)
        agent.last_actions[:] = TURN_LEFT  # the first action: a turn, which moves no belief
        agent.act(second, active)
        beliefs[lagged] = agent.state().belief[0]
    padded = np.pad(MAP, 1, constant_values=1)  # the crops in the map frame
    crops = [padded[r : r + 3, c : c + 3] for r, c in ((1, 1), (1, 3))]
    once = corrected_belief(uniform_belief(MAP), measurement_likelihood(crops[0], MAP), 2.0, 1.0)
    np.testing.assert_allclose(beliefs[True], once, atol=1e-6)
    twice = corrected_belief(once, measurement_likelihood(crops[1], MAP), 2.0, 1.0)
    np.testing.assert_allclose(beliefs[False], twice, atol=1e-6)


def test_mcse_has_no_lagged_update():
    from cmn_taichi.config import AgentConfig, RunConfig
    from cmn_taichi.errors import CmnError

    with pytest.raises(CmnError, match="lagged update"):
        make_agent("mcse", RunConfig(agent=AgentConfig(lagged_update=True)))


def test_transition_p_step_moves_the_share_of_a_cell_a_step_covers(taichi_cpu):
    """--transition-p step: eq. 1 (the NumPy reference) with p = 0.15 / MPP, here 0.5 at MPP
    0.3, on every move, drawing nothing."""
    from cmn_taichi.config import AgentConfig, RunConfig
    from cmn_taichi.filter.bayes import predictive_belief

    agent = make_agent("cmn", RunConfig(agent=AgentConfig(transition_p="step")))
    localizer = agent.localizer
    occupancy = OccupancyMap(MAP, GridSpec(0.0, 1.5, 0.3, *MAP.shape))
    _start(localizer, occupancy)
    for _ in range(2):
        before = localizer.belief()[0].astype(np.float64)
        localizer.predict(np.array([EAST]), np.array([True]))
        expected = predictive_belief(before, MAP, EAST, 0.15 / 0.3)
        np.testing.assert_allclose(localizer.belief()[0], expected, atol=1e-7)
