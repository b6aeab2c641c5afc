"""The one episode loop (benchmark/run/episode.py): its ends, its hooks, and training
that goes on across calls exactly as in one call."""

from __future__ import annotations

import numpy as np
import pytest

from benchmark.env.plant_env import PlantEnv
from benchmark.run.episode import TrainingStats, run_episode, train


class Recorder:
    """A deterministic policy that records what the loop tells it."""

    def __init__(self) -> None:
        self.transitions: list[tuple] = []
        self.updates = 0

    def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
        assert explore
        return np.array([12.0 * observation[2] + 3.0 * observation[3]])

    def observe(self, observation, action, next_observation, terminated) -> None:
        self.transitions.append((observation.copy(), action, next_observation.copy(), terminated))

    def update(self) -> dict[str, float]:
        self.updates += 1
        return {"update": float(self.updates)}


@pytest.fixture
def env():
    e = PlantEnv("cartpole", {"beta_disturbance": {}}, episode_steps=120)
    yield e
    e.close()


def test_an_episode_stops_at_a_fall_and_calls_the_hook_every_step(env):
    obs, _ = env.reset(seed=0, options={"error": np.array([0.0, 0.0, 0.7, 0.0])})
    seen = []
    part = run_episode(env, lambda o: np.zeros(1), obs, 500, on_step=lambda t, a: seen.append(t))
    assert part.ended and part.failure == "fall"
    assert 0 < part.steps < 500 and seen == list(range(part.steps))
    assert part.violations >= 1 and part.losses == {}
    np.testing.assert_array_equal(part.observation, env.error)


def test_an_episode_cut_short_has_not_ended(env):
    obs, _ = env.reset(seed=0, options={"error": np.zeros(4)})
    part = run_episode(env, lambda o: np.zeros(1), obs, 5)
    assert (part.steps, part.ended, part.failure, part.violations) == (5, False, None, 0)


def test_training_in_pieces_equals_training_in_one_call():
    def trained(pieces: list[int]) -> tuple[Recorder, TrainingStats]:
        # a fresh environment each: the Beta disturbance's (a, b) is drawn once per env
        env = PlantEnv("cartpole", {"beta_disturbance": {}}, episode_steps=120)
        agent, stats = Recorder(), TrainingStats()
        obs, _ = env.reset(seed=4)
        done = []
        for n in pieces:
            obs = train(env, agent, obs, n, stats, progress=done.append)
        env.close()
        assert sum(done) == sum(pieces)
        return agent, stats

    whole, whole_stats = trained([700])
    pieces, piece_stats = trained([37, 263, 400])
    assert whole_stats.episodes >= 2  # episodes ended (and were reset) inside the pieces
    assert whole_stats == piece_stats and whole_stats.losses == {"update": 700.0}
    assert len(whole.transitions) == len(pieces.transitions) == 700
    for a, b in zip(whole.transitions, pieces.transitions, strict=True):
        np.testing.assert_array_equal(a[0], b[0])
        np.testing.assert_array_equal(a[2], b[2])
        assert a[3] == b[3]
    # each transition starts where the last one ended, except after the resets
    breaks = sum(
        not np.array_equal(s_next, s)
        for (_, _, s_next, _), (s, *_) in zip(
            whole.transitions[:-1], whole.transitions[1:], strict=True
        )
    )
    assert breaks in (whole_stats.episodes - 1, whole_stats.episodes)
