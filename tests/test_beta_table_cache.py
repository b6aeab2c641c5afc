"""The Beta table cache of a batched evaluation (:class:`BetaTableCache`): a cell evaluates
its test environment at every checkpoint, and from the second on every episode takes its
Beta table from the cache instead of drawing it, with every row as a fresh environment's
and as the one-at-a-time reference's, whatever else draws from the episode's generator
(a table has a generator of its own)."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest

from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.beta_table_cache import BetaTableCache
from benchmark.env.plant_env import PlantEnv
from benchmark.env.variations import BetaDisturbance
from benchmark.run.evaluation import EvaluationPlan, evaluate
from benchmark.run.evaluation_oracle import evaluate_one_by_one
from benchmark.scenario_file import EnvelopeGrid
from tests.cartpole_agents import built_agent, opened_cartpole
from tests.test_batched_evaluation import assert_same_rows, same_value

GRID = EnvelopeGrid(states=("x", "theta"), size=5, steps=60)
EPISODES, STEPS = 3, 100
CHECKPOINTS = (("lmi", None), ("tests.plugin_example.my_agent:ScaledGainAgent", {"gain": 0.5}))
"""Two policies that act differently, standing for one agent at two checkpoints."""

cartpole = pytest.fixture(opened_cartpole, scope="module", name="cartpole")


@pytest.fixture(name="draws")
def counted_draws(monkeypatch) -> list[int]:
    """A list that grows by one at every Beta table drawn from a generator."""
    calls: list[int] = []
    draw = BetaDisturbance._independent

    def counted(self, rng, a, b, rows):
        calls.append(1)
        return draw(self, rng, a, b, rows)

    monkeypatch.setattr(BetaDisturbance, "_independent", counted)
    return calls


def evaluated(
    env, cartpole, checkpoint: tuple[str, dict | None], draws: list[int]
) -> tuple[list[dict], int]:
    """The rows of the evaluation of ``checkpoint`` (an agent's name and options) on
    ``env``, and the Beta tables it drew."""
    _, design = cartpole
    agent = built_agent(cartpole, *checkpoint)
    batched = isinstance(env, PlantEnvBatch)
    act = partial(agent.act_batch if batched else agent.act, explore=False)
    before = len(draws)
    plan = EvaluationPlan((), ("omega", "reset"), EPISODES, STEPS, GRID, trajectories=0)
    evaluation = evaluate if batched else evaluate_one_by_one
    rows, _, _ = evaluation(env, act, design, plan, 3, 1)
    return rows, len(draws) - before


def fresh(variations, batched: bool):
    if batched:
        return PlantEnvBatch("cartpole", variations, 4, episode_steps=STEPS, one_run=True)
    return PlantEnv("cartpole", variations, episode_steps=STEPS)


def assert_as_on_fresh_environments(rows, variations, cartpole, draws) -> None:
    """``rows`` (a second checkpoint's) are those a fresh batch and a fresh one-at-a-time
    environment give at that checkpoint."""
    for batched in (True, False):
        reference = fresh(variations, batched)
        try:
            expected, _ = evaluated(reference, cartpole, CHECKPOINTS[1], draws)
        finally:
            reference.close()
        assert_same_rows(rows, expected)


@pytest.mark.parametrize(
    "variations",
    [
        {"beta_disturbance": {}},
        {"beta_disturbance": {"per_episode": True}},
        {"beta_disturbance": {}, "actuator_noise": {"std": 0.5}},
        {"beta_disturbance": {}, "actuation_latency": {"steps": 2, "random": True}},
    ],
)
def test_a_second_checkpoint_takes_every_table_from_the_cache(cartpole, draws, variations):
    """Every episode of a second checkpoint (Ω, reset and grid starts) takes its table from
    the cache, also where the environment draws the start or another variation draws
    from the episode's generator, and its rows are a fresh environment's. Ω and reset
    episode ``k`` share their seed and length, so their table: at the first checkpoint
    the reset episodes take the Ω episodes' already."""
    env = fresh(variations, batched=True)
    try:
        first, first_draws = evaluated(env, cartpole, CHECKPOINTS[0], draws)
        second, second_draws = evaluated(env, cartpole, CHECKPOINTS[1], draws)
        (beta,) = [v for v in env._variations if isinstance(v.copies[0], BetaDisturbance)]
        episodes = 2 * EPISODES + GRID.size**2
        assert beta.cache.misses == episodes - EPISODES
        assert beta.cache.hits == EPISODES + episodes
    finally:
        env.close()
    assert len(first) == len(second) == episodes
    assert (first_draws, second_draws) == (episodes - EPISODES, 0)
    assert_as_on_fresh_environments(second, variations, cartpole, draws)
    # the two checkpoints act differently
    assert any(not same_value(a["return"], b["return"]) for a, b in zip(first, second, strict=True))


def test_the_one_at_a_time_reference_draws_every_table(cartpole, draws):
    """A :class:`PlantEnv`'s resets never promise an episode's length, so its Beta
    tables are whole and drawn at every reset, never taken from a cache."""
    env = fresh({"beta_disturbance": {}}, batched=False)
    try:
        first, first_draws = evaluated(env, cartpole, CHECKPOINTS[0], draws)
        again, again_draws = evaluated(env, cartpole, CHECKPOINTS[0], draws)
    finally:
        env.close()
    assert first_draws == again_draws == len(first)
    assert_same_rows(again, first)


def test_a_hit_leaves_the_generator_as_the_draws_would_and_the_cap_holds():
    copy = BetaDisturbance(0.5, (0.5, 5.0), False, 2, 30)

    def drawn(rows: int | None, cache: BetaTableCache | None) -> tuple[np.ndarray, float]:
        copy.prepare_reset(rows, cache)
        rng = np.random.default_rng(7)
        copy.reset(rng)
        return copy.table, rng.random()  # the next draw shows the generator's state

    whole, after = drawn(None, None)
    expected, short_after = drawn(10, None)
    assert whole.shape == (30, 2) and np.isfinite(whole).all()
    # a short table is the whole one's first rows, and the generator goes on as after it
    np.testing.assert_array_equal(expected, whole[:10])
    assert short_after == after
    cache = BetaTableCache()
    for hits in (0, 1, 2):
        table, next_draw = drawn(10, cache)
        np.testing.assert_array_equal(table, expected)
        assert next_draw == after and cache.hits == hits and cache.misses == 1
    assert cache.bytes == 10 * 2 * 8
    full = BetaTableCache(max_bytes=10 * 2 * 8 - 1)  # no room for the table: drawn each time
    for _ in range(2):
        np.testing.assert_array_equal(drawn(10, full)[0], expected)
    assert full.hits == 0 and full.misses == 2 and full.bytes == 0


def test_tables_are_kept_until_their_numbers_fill_the_cap_exactly():
    """Tables of 160 bytes each (10 rows × 2 inputs × 8 bytes) from three generator
    states into a cap of exactly two: the first two are kept (the cap reached, not
    passed), the third is drawn each time."""
    copy = BetaDisturbance(0.5, (0.5, 5.0), False, 2, 30)
    cache = BetaTableCache(max_bytes=2 * 10 * 2 * 8)
    for _ in range(2):
        for seed in (1, 2, 3):
            copy.prepare_reset(10, cache)
            copy.reset(np.random.default_rng(seed))
    assert cache.bytes == 2 * 10 * 2 * 8
    assert (cache.hits, cache.misses) == (2, 4)
