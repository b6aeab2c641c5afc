"""The batched plant and the batched control loop against one environment per episode.

The oracle is :class:`~benchmark.env.plant_env.PlantEnv` stepped alone (itself checked
against METHOD's equations in ``tests/test_env_oracle.py``): ``N`` environments reset
with the same seeds and starts, stepped with the same actions, must give the same
observations, rewards, ends, violations and failures, bit for bit, under every kind of
variation (their draws come from each episode's own generator, in the same order).
"""

from __future__ import annotations

import ctypes

import numpy as np
import pytest

from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.plant_env import PlantEnv
from benchmark.env.variations import BetaDisturbance
from benchmark.plants.batched import FMUPlantBatch, PlantBatch, open_plant_batch
from benchmark.plants.fmu import FMUPlant
from benchmark.plants.plant_file import load_plant_definition

GET_FLOAT64 = ctypes.CFUNCTYPE(
    ctypes.c_int,
    ctypes.c_void_p,
    ctypes.c_void_p,
    ctypes.c_size_t,
    ctypes.POINTER(ctypes.c_double),
    ctypes.c_size_t,
)
"""``fmi3GetFloat64``'s signature."""

CONDITIONS = {
    "nominal": {},
    "beta": {"beta_disturbance": {}},
    "beta_authors": {"beta_disturbance": {"law": "authors"}, "actuator_noise": {"std": 0.5}},
    "beta_and_push": {
        "beta_disturbance": {"per_episode": True},
        "push": {"magnitude": {"dist_x_acc": 3.0}, "rate_hz": 3.0, "duration_steps": 2},
    },
    "latency_and_noise": {
        "actuation_latency": {"steps": 2, "random": True},
        "observation_latency": {"steps": 1},
        "observation_noise": {"std": {"theta": 0.02, "x": 0.01}},
        "actuator_noise": {"std": 0.5},
    },
    "saturation_and_parameters": {
        "actuator_saturation": {"limit": 6.0},
        "parameters": {"mass_pole": [0.05, 0.3], "friction_cart": 2.0},
    },
}


def step_alone(envs, first, actions_of, steps):
    """Each environment stepped alone from its first observation until it ends: per
    step, its outputs."""
    out = []
    for i, env in enumerate(envs):
        record, obs = [], first[i]
        for t in range(steps):
            obs, reward, terminated, truncated, info = env.step(actions_of(t, i, obs))
            record.append(
                (obs.copy(), reward, terminated, truncated, info["violation"], info["failure"])
            )
            if terminated or truncated:
                break
        out.append(record)
    return out


def step_batched(batch, first, actions_of, steps):
    """The batch's slots stepped together, each dropped from ``rows`` when it ends."""
    out = [[] for _ in range(batch.size)]
    running = list(range(batch.size))
    obs = {i: first[i] for i in running}
    for t in range(steps):
        if not running:
            break
        rows = np.array(running)
        actions = np.stack([actions_of(t, i, obs[i]) for i in running])
        result = batch.step(rows, actions)
        for j, i in enumerate(running):
            obs[i] = result.observations[j]
            out[i].append(
                (
                    result.observations[j].copy(),
                    float(result.rewards[j]),
                    bool(result.terminated[j]),
                    bool(result.truncated[j]),
                    bool(result.violations[j]),
                    result.failures[j],
                )
            )
        running = [
            i for j, i in enumerate(running) if not (result.terminated[j] or result.truncated[j])
        ]
    return out


def assert_same_records(alone, batched):
    assert [len(r) for r in batched] == [len(r) for r in alone]
    for a_rec, b_rec in zip(alone, batched, strict=True):
        for a, b in zip(a_rec, b_rec, strict=True):
            np.testing.assert_array_equal(b[0], a[0])
            assert b[1:] == a[1:]


GAIN = np.array([2.0, 4.0, 40.0, 8.0])  # u = G e + noise keeps the pole up from most starts


def noisy_feedback(seed, steps, size, noise=4.0):
    """Actions ``G e + U(−noise, noise)``, beyond ±15 N at times (the plant clips)."""
    table = np.random.default_rng(seed).uniform(-noise, noise, (steps, size, 1))
    return lambda t, i, obs: GAIN @ obs + table[t, i]


@pytest.mark.parametrize("condition", sorted(CONDITIONS))
def test_the_batch_steps_as_each_environment_alone(condition):
    variations, size, steps = CONDITIONS[condition], 5, 120
    seeds = [11, 12, 13, 14, 15]
    starts = [None, np.array([0.3, 0.0, -0.5, 0.2]), None, np.array([0.0, 0.0, 0.79, 0.0]), None]
    alone = [PlantEnv("cartpole", variations, episode_steps=100) for _ in range(size)]
    batch = PlantEnvBatch("cartpole", variations, size, episode_steps=100)
    try:
        first = []
        for i in range(size):
            options = None if starts[i] is None else {"error": starts[i]}
            obs_a, info_a = alone[i].reset(seed=seeds[i], options=options)
            obs_b, info_b = batch.reset(i, seed=seeds[i], options=options)
            np.testing.assert_array_equal(obs_b, obs_a)
            np.testing.assert_array_equal(batch.errors[i], alone[i].error)
            assert info_b == info_a
            first.append(obs_a)
        act = noisy_feedback(3, steps, size)
        expected = step_alone(alone, first, act, steps)
        got = step_batched(batch, first, act, steps)
        assert_same_records(expected, got)
        # the episodes end in different ways: a fall, a truncation after 100 steps
        ends = {(r[-1][2], r[-1][3], r[-1][5]) for r in expected}
        assert len(ends) >= 2
    finally:
        batch.close()
        for env in alone:
            env.close()


def test_terminate_on_violation_and_a_second_episode_in_a_slot():
    variations = {"beta_disturbance": {}}
    alone = PlantEnv("cartpole", variations, terminate_on_violation=True)
    batch = PlantEnvBatch("cartpole", variations, 2, terminate_on_violation=True)
    try:
        act = noisy_feedback(5, 300, 2, noise=30.0)
        for seed in (1, 2):  # slot 1 runs two episodes, the second after the first ended
            first = [alone.reset(seed=seed)[0]]
            batch.reset(1, seed=seed)
            (expected,) = step_alone([alone], first, lambda t, i, o: act(t, 1, o), 300)
            record, obs = [], first[0]
            for t in range(300):
                result = batch.step(np.array([1]), act(t, 1, obs)[None])
                obs = result.observations[0]
                record.append(
                    (
                        obs.copy(),
                        float(result.rewards[0]),
                        bool(result.terminated[0]),
                        bool(result.truncated[0]),
                        bool(result.violations[0]),
                        result.failures[0],
                    )
                )
                if result.terminated[0] or result.truncated[0]:
                    break
            assert_same_records([expected], [record])
            assert record[-1][2] and record[-1][4]  # ended by a violation
        assert batch.steps[0] == 0  # slot 0 never stepped
    finally:
        batch.close()
        alone.close()


def test_a_plant_failure_ends_one_episode_and_not_the_others():
    batch = PlantEnvBatch("cartpole", {}, 3)
    reference = PlantEnv("cartpole")
    try:
        for i in range(3):
            batch.reset(i, seed=i)
        plant = batch.plants.plants[1]
        plant._fmu.setFloat64([plant._param_ref["solver_step"]], [-1.0])  # doStep fails
        batch.plants._arrays()  # made: the compiled loop's arrays and functions
        arrays = batch.plants._loop_arrays
        get = GET_FLOAT64(arrays.get)
        nan_at = int(batch.plants._handles[2])

        @GET_FLOAT64
        def nan_state_with_status_ok(instance, refs, n, values, n_values):  # an FMU that
            status = get(instance, refs, n, values, n_values)  # reports NaN, status OK
            if instance == nan_at:
                values[2] = np.nan
            return status

        arrays.get = ctypes.cast(nan_state_with_status_ok, ctypes.c_void_p).value
        result = batch.step(np.arange(3), np.ones((3, 1)))
        assert list(result.terminated) == [False, True, True]
        assert not result.violations[0] and result.violations[1] and result.violations[2]
        assert "doStep" in result.failures[1] and "status" in result.failures[1]
        assert result.failures[2].startswith("FMU cartpole: non-finite state [")
        assert "nan" in result.failures[2]
        arrays.get = ctypes.cast(get, ctypes.c_void_p).value
        # the failed slots keep their last error; slot 0 stepped as it would alone
        reference.reset(seed=0)
        obs, *_ = reference.step(np.array([1.0]))
        np.testing.assert_array_equal(result.observations[0], obs)
        for i in (1, 2):
            np.testing.assert_array_equal(result.observations[i], batch.slots[i].error)
            np.testing.assert_array_equal(batch.errors[i], batch.slots[i].error)
        # slot 0 goes on; the failed ones recover at their next reset
        result = batch.step(np.array([0]), np.array([[1.0]]))
        assert result.failures == [None]
        for i in (1, 2):
            obs, info = batch.reset(i, seed=7)
            assert info["failure"] is None and np.isfinite(obs).all()
        result = batch.step(np.arange(1, 3), np.zeros((2, 1)))
        assert result.failures == [None, None]
    finally:
        batch.close()
        reference.close()


def test_the_generic_batch_loops_over_any_plants_with_the_same_results():
    spec = load_plant_definition("cartpole").spec
    variations = CONDITIONS["latency_and_noise"]
    generic = PlantEnvBatch(
        "cartpole",
        variations,
        3,
        open_plants=lambda s, n: PlantBatch([FMUPlant(s) for _ in range(n)]),
    )
    fmu = PlantEnvBatch("cartpole", variations, 3)
    assert type(generic.plants) is PlantBatch and type(fmu.plants) is FMUPlantBatch
    try:
        first = [[batch.reset(i, seed=40 + i)[0] for i in range(3)] for batch in (generic, fmu)]
        act = noisy_feedback(9, 60, 3)
        assert_same_records(
            step_batched(fmu, first[1], act, 60), step_batched(generic, first[0], act, 60)
        )
        # one failing instance of the generic batch: the others step
        for i in range(3):
            generic.reset(i, seed=i)
        broken = generic.plants.plants[0]
        broken._fmu.setFloat64([broken._param_ref["solver_step"]], [-1.0])
        failures = generic.plants.step(np.arange(3), np.zeros((3, 1)))
        assert list(failures) == [0] and "status" in failures[0]
    finally:
        generic.close()
        fmu.close()
    assert spec.kind == "fmu"


def test_the_batched_plant_shares_one_extracted_fmu_and_closes_it(tmp_path, monkeypatch):
    monkeypatch.setenv("TMPDIR", str(tmp_path))
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", None)
    spec = load_plant_definition("cartpole").spec
    batch = open_plant_batch(spec, 4)
    folders = list(tmp_path.glob("phydrl-bench-fmu-*"))
    assert len(folders) == 1
    for i, plant in enumerate(batch.plants):
        plant.reset(np.array([0.1 * i, 0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(batch.plants[3].reset(np.array([0.3, 0, 0, 0])), [0.3, 0, 0, 0])
    failures = batch.step(np.array([0, 2]), np.array([[50.0], [-50.0]]))  # clipped to ±15
    assert failures == {}
    single = FMUPlant(spec)
    single.reset(np.array([0.0, 0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(batch.states[0], single.step(np.array([15.0])))
    single.reset(np.array([0.2, 0.0, 0.0, 0.0]))
    np.testing.assert_array_equal(batch.states[2], single.step(np.array([-15.0])))
    single.close()
    np.testing.assert_array_equal(batch.states[1], [0.1, 0.0, 0.0, 0.0])  # not stepped
    batch.close()
    assert list(tmp_path.glob("phydrl-bench-fmu-*")) == []


SHORT = 40
"""The steps promised to :meth:`PlantEnvBatch.reset` in the Beta-table tests."""


def beta_table(batch, slot: int) -> np.ndarray:
    """The Beta disturbance table of ``slot``'s episode, ``(T, d)``."""
    (copy,) = [v for v in batch.slots[slot].variations if isinstance(v, BetaDisturbance)]
    return copy.table


def test_beta_tables_are_drawn_only_as_far_as_a_promised_episode_goes():
    variations = {  # beside the Beta, variations that draw nothing
        "beta_disturbance": {"per_episode": True},
        "actuator_saturation": {"limit": 10.0},
        "actuation_latency": {"steps": 1},
        "parameters": {"mass_pole": 0.2},
    }
    size = 3
    starts = [np.array([0.1, 0.0, 0.2, 0.0]), None, np.array([0.0, 0.1, -0.3, 0.0])]
    alone = [PlantEnv("cartpole", variations, episode_steps=100) for _ in range(size)]
    batch = PlantEnvBatch("cartpole", variations, size, episode_steps=100)
    try:
        first = []
        for i in range(size):
            options = None if starts[i] is None else {"error": starts[i]}
            first.append(alone[i].reset(seed=20 + i, options=options)[0])
            obs, _ = batch.reset(i, seed=20 + i, options=options, steps=SHORT)
            np.testing.assert_array_equal(obs, first[i])
        for i in range(size):
            expected = [v for v in alone[i].variations if isinstance(v, BetaDisturbance)][0].table
            table = beta_table(batch, i)
            # the rows read only, a drawn start or not
            assert table.shape == (SHORT, expected.shape[1])
            np.testing.assert_array_equal(table, expected[:SHORT])
        act = noisy_feedback(4, SHORT, size, noise=1.0)
        assert_same_records(
            step_alone(alone, first, act, SHORT), step_batched(batch, first, act, SHORT)
        )
    finally:
        batch.close()
        for env in alone:
            env.close()


def test_the_table_batch_holds_the_rows_read_and_grows_for_a_whole_table():
    """Short episodes in every slot: the batch's array holds their rows only (6,400 grid
    starts of 150 steps would otherwise hold 1,000 rows each). A slot's whole table later
    grows the array; the short tables already held keep their numbers and their copies'
    views, and every slot's episode then steps as alone."""
    variations = {"beta_disturbance": {"per_episode": True}}
    size, start = 3, {"error": np.array([0.1, 0.0, 0.2, 0.0])}
    alone = [PlantEnv("cartpole", variations, episode_steps=100) for _ in range(size)]
    batch = PlantEnvBatch("cartpole", variations, size, episode_steps=100)
    try:
        first = []
        for i in range(size - 1):
            first.append(alone[i].reset(seed=40 + i, options=start)[0])
            batch.reset(i, seed=40 + i, options=start, steps=SHORT)
        (tables,) = [v for v in batch._variations if hasattr(v, "tables")]
        width = len(batch.plant_spec.disturbance_names)
        assert tables.tables.shape == (size, SHORT, width)
        short = [beta_table(batch, i).copy() for i in range(size - 1)]
        first.append(alone[-1].reset(seed=40 + size - 1, options=start)[0])
        batch.reset(size - 1, seed=40 + size - 1, options=start)  # no promise: T rows
        assert tables.tables.shape == (size, 100, width)
        for i in range(size):
            table = beta_table(batch, i)
            assert np.shares_memory(table, tables.tables)
            expected = [v for v in alone[i].variations if isinstance(v, BetaDisturbance)][0].table
            np.testing.assert_array_equal(table, expected[: len(table)])
        for i in range(size - 1):
            np.testing.assert_array_equal(beta_table(batch, i), short[i])
            # past its promise a slot reads NaN, never another episode's draws
            assert np.isnan(tables.tables[i, SHORT:]).all()
        act = noisy_feedback(5, SHORT, size, noise=1.0)
        assert_same_records(
            step_alone(alone, first, act, SHORT), step_batched(batch, first, act, SHORT)
        )
    finally:
        batch.close()
        for env in alone:
            env.close()


@pytest.mark.parametrize(
    "variations",
    [
        {"beta_disturbance": {}, "actuator_noise": {"std": 0.1}},
        {"beta_disturbance": {}, "push": {"magnitude": 1.0, "rate_hz": 1.0}},
        {"beta_disturbance": {}, "parameters": {"mass_pole": [0.05, 0.3]}},
        {"beta_disturbance": {}, "observation_latency": {"steps": 2, "random": True}},
    ],
)
def test_beta_tables_are_drawn_short_where_another_variation_draws_after_them(variations):
    """The table has a generator of its own, so drawing it short changes no other draw:
    the episode is the one-at-a-time environment's, whose table is whole."""
    batch = PlantEnvBatch("cartpole", variations, 1, episode_steps=100)
    reference = PlantEnv("cartpole", variations, episode_steps=100)
    try:
        start = {"error": np.array([0.1, 0.0, 0.2, 0.0])}
        first = [reference.reset(seed=3, options=start)[0]]
        np.testing.assert_array_equal(
            batch.reset(0, seed=3, options=start, steps=SHORT)[0], first[0]
        )
        expected = [v for v in reference.variations if isinstance(v, BetaDisturbance)][0].table
        np.testing.assert_array_equal(beta_table(batch, 0), expected[:SHORT])
        act = noisy_feedback(6, SHORT, 1, noise=1.0)
        assert_same_records(
            step_alone([reference], first, act, SHORT), step_batched(batch, first, act, SHORT)
        )
    finally:
        batch.close()
        reference.close()


def test_an_action_of_the_wrong_size_is_refused_not_broadcast():
    """The planar drone has two motors: one number is not an action of it. Before, the
    single environment and the batch broadcast it onto both motors and stepped."""
    env = PlantEnv("quadrotor_2d")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"an action of 2 entries, not \(1,\)"):
        env.step(np.array([0.1]))
    env.close()
    batch = PlantEnvBatch("quadrotor_2d", (), 3, episode_steps=10)
    for slot in range(3):
        batch.reset(slot, seed=slot)
    with pytest.raises(ValueError, match=r"actions of shape \(3, 2\), not \(3, 1\)"):
        batch.step(None, np.zeros((3, 1)))
    with pytest.raises(ValueError, match=r"actions of shape \(2, 2\), not \(2,\)"):
        batch.step(np.array([0, 2]), np.zeros(2))
    stepped = batch.step(None, np.zeros((3, 2)))
    assert stepped.observations.shape == (3, 6)
    batch.close()
