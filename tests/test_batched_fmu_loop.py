"""The compiled stepping loop of the FMU batch (``benchmark/plants/fmu_loop.c``) against
plants of their own stepped through their own calls from Python (:meth:`FMUPlant.step`),
on the cart-pole (FMI 3.0) and the test oscillator (FMI 2.0): the same states bit for
bit, the same failure reasons, and step counters that the instances' own steps go on
from (both FMUs refuse a ``doStep`` whose communication point is not their time).
"""

from __future__ import annotations

import numpy as np
import pytest

from benchmark.errors import PlantFailure
from benchmark.plants import c_library, fmu_loop
from benchmark.plants.batched import FMUPlantBatch, PlantBatch
from benchmark.plants.fmu import FMUPlant
from benchmark.plants.plant_file import load_plant_definition
from tests.test_fmi2_plant import fmu_path, oscillator_spec  # noqa: F401 (fmu_path: a fixture)

SIZE, STEPS, BROKEN_AT = 4, 12, 4


def cartpole_breaks(plant, disturbance: np.ndarray) -> None:
    """The cart-pole's next doStep fails (a solver step it refuses)."""
    plant._fmu.setFloat64([plant._param_ref["solver_step"]], [-1.0])


def oscillator_breaks(plant, disturbance: np.ndarray) -> None:
    """The oscillator's next doStep fails (a disturbance that overflows its state)."""
    disturbance[:] = 1e308


class OwnPlants(PlantBatch):
    """``N`` plants of their own, each stepped through its own :meth:`FMUPlant.step`."""

    def step(self, rows, actions, disturbances=None) -> dict[int, str]:
        failures = {}
        for j, i in enumerate(rows.tolist()):
            try:
                self.states[i] = self.plants[i].step(actions[j], disturbances[j])
            except PlantFailure as failure:
                failures[i] = failure.reason
        return failures


def stepped(spec, breaks, compiled: bool) -> dict:
    """``SIZE`` instances from spread starts, stepped ``STEPS`` times on seeded rows,
    actions and disturbances, instance 1 broken before step ``BROKEN_AT`` (and left out
    after its failure): every state and failure, each instance's step count, and
    instance 0's own step after the batch's."""
    if compiled:
        batch = FMUPlantBatch(spec, SIZE)
    else:
        batch = OwnPlants([FMUPlant(spec) for _ in range(SIZE)])
    rng = np.random.default_rng(5)
    out: dict = {"states": [], "failures": []}
    try:
        for i, plant in enumerate(batch.plants):
            plant.reset(np.linspace(0.01, 0.04, spec.n_state) * i)
        failed: set[int] = set()
        for t in range(STEPS):
            rows = np.array([i for i in np.flatnonzero(rng.random(SIZE) < 0.8) if i not in failed])
            if t == BROKEN_AT:
                rows = np.union1d(rows, [1])
            actions = rng.normal(0.0, 8.0, (len(rows), spec.n_action))
            disturbances = rng.normal(0.0, 1.0, (len(rows), len(spec.disturbance_names)))
            if t == BROKEN_AT:
                breaks(batch.plants[1], disturbances[np.flatnonzero(rows == 1)[0]])
            failures = batch.step(rows, actions, disturbances)
            failed |= set(failures)
            states = [p._state for i, p in enumerate(batch.plants) if i not in failed]
            out["states"].append(np.array(states))
            out["failures"].append(failures)
        out["steps"] = [plant._k for plant in batch.plants]
        out["own_step"] = batch.plants[0].step(np.ones(spec.n_action)).copy()
    finally:
        batch.close()
    return out


@pytest.mark.parametrize("plant", ["cartpole", "oscillator"])
def test_the_compiled_loop_steps_as_the_instances_own_calls(plant, fmu_path):  # noqa: F811
    if plant == "cartpole":
        spec, breaks = load_plant_definition("cartpole").spec, cartpole_breaks
    else:
        spec, breaks = oscillator_spec(fmu_path), oscillator_breaks
    compiled = stepped(spec, breaks, True)
    python = stepped(spec, breaks, False)
    for a, b in zip(compiled["states"], python["states"], strict=True):
        np.testing.assert_array_equal(a, b)
    assert compiled["failures"] == python["failures"]
    failures = [f for f in compiled["failures"] if f]
    assert len(failures) == 1 and list(failures[0]) == [1]
    assert f"FMU {spec.name}: doStep at t=" in failures[0][1]
    assert "returned FMI status 3" in failures[0][1]
    assert compiled["steps"] == python["steps"] and compiled["steps"][0] > 0
    np.testing.assert_array_equal(compiled["own_step"], python["own_step"])


def test_the_loop_is_built_once_into_the_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    loop = fmu_loop.compiled_loop.__wrapped__()
    built = list((tmp_path / "phydrl-bench").iterdir())
    assert loop is not None and len(built) == 1 and built[0].suffix == ".so"
    assert built[0].name.startswith("fmu_loop-")
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    assert fmu_loop.compiled_loop.__wrapped__() is not None  # found, not rebuilt


def test_without_a_compiler_the_loop_is_refused_naming_it(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setenv("CC", str(tmp_path / "no-such-compiler"))
    with pytest.raises(c_library.CompilerMissing, match="no C compiler .*no-such-compiler"):
        fmu_loop.compiled_loop.__wrapped__()
    assert not (tmp_path / "phydrl-bench").exists() or not any(
        (tmp_path / "phydrl-bench").iterdir()
    )


def test_rows_and_arrays_the_loop_would_read_past_are_refused():
    batch = FMUPlantBatch(load_plant_definition("cartpole").spec, 2)
    try:
        for plant in batch.plants:
            plant.reset(np.zeros(4))
        with pytest.raises(IndexError, match="rows"):
            batch.step(np.array([0, 2]), np.zeros((2, 1)))
        with pytest.raises(ValueError, match="actions of shape"):
            batch.step(np.array([0, 1]), np.zeros((1, 1)))
        with pytest.raises(ValueError, match="disturbances of shape"):
            batch.step(None, np.zeros((2, 1)), np.zeros((2, 1)))
        assert batch.step(None, np.zeros((2, 1)), np.zeros((2, 2))) == {}
    finally:
        batch.close()
