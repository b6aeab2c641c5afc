"""What an FMU's step says beyond OK reaches the harness, in a plant's own steps and in the
batch's compiled loop alike: a request to terminate (FMI 3.0 ``terminateSimulation``, FMI
2.0 Discard with ``fmi2Terminated``) and an FMI 3.0 early return end the episode with a
plant failure that says so; a Warning is counted per episode and logged once, its result
used.

The FMUs are the test FMUs of :mod:`tests.vanderpol_fmus` (FMI 3.0) and
:mod:`tests.test_fmi2_plant` (FMI 2.0), compiled with a wrapper that renames the model's
``doStep`` (and ``SetFloat64`` or ``GetBooleanStatus``) and exports its own in their
place, acting from :data:`FROM_T` on as each variant says.
"""

from __future__ import annotations

import logging
import subprocess
import zipfile
from pathlib import Path
from types import SimpleNamespace

import fmpy
import numpy as np
import pandas as pd
import pytest

from benchmark.env.batched_env import PlantEnvBatch
from benchmark.env.plant_env import PlantEnv
from benchmark.errors import PlantFailure
from benchmark.plants.batched import FMUPlantBatch, PlantBatch
from benchmark.plants.fmu import FMUPlant
from benchmark.plants.interface import PlantSpec
from benchmark.plants.plant_file import load_plant_definition
from benchmark.report.notes import warnings_notes
from benchmark.run.episode import TrainingStats, start_episode, train
from benchmark.run.evaluation import EvaluationPlan, evaluate
from benchmark.run.evaluation_oracle import evaluate_one_by_one
from benchmark.safety.plant_design import design_for
from tests.test_batched_fmu_loop import OwnPlants
from tests.test_fmi2_plant import MODEL_IDENTIFIER, SOURCE_DIR, oscillator_spec
from tests.vanderpol_fmus import (
    HEADERS,
    IDENTIFIER,
    SOURCE,
    model_description,
    plant_data,
    write_plant,
)

PERIOD = 0.05  # s, both plants' control period
FROM_T = 0.2  # s, where the variants start to act: the fifth step
START = np.array([0.1, 0.0])

FMI3_WRAPPER = r"""
#include "fmi3Functions.h"
#undef fmi3DoStep
#define fmi3DoStep model_do_step
#undef fmi3SetFloat64
#define fmi3SetFloat64 model_set_float64
#include "vanderpol.c"
#undef fmi3DoStep
#undef fmi3SetFloat64

/* WRAP_CLAMP: an input u beyond +-WRAP_CLAMP is clamped to it and logged; the call returns
 * Warning */
fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[], size_t nvr,
                          const fmi3Float64 values[], size_t nValues) {
#ifdef WRAP_CLAMP
    VanDerPol *p = instance;
    fmi3Float64 clamped[N_VR] = {0};
    int any = 0;
    if (nvr > N_VR) return model_set_float64(instance, vr, nvr, values, nValues);
    for (size_t i = 0; i < nvr; i++) {
        clamped[i] = values[i];
        if (vr[i] == VR_U && fabs(values[i]) > WRAP_CLAMP) {
            char message[128];
            clamped[i] = copysign(WRAP_CLAMP, values[i]);
            snprintf(message, sizeof message, "input u = %g clamped to %g", values[i], clamped[i]);
            p->log_message(p->environment, fmi3Warning, "logStatusWarning", message);
            any = 1;
        }
    }
    fmi3Status status = model_set_float64(instance, vr, nvr, clamped, nValues);
    return status == fmi3OK && any ? fmi3Warning : status;
#else
    return model_set_float64(instance, vr, nvr, values, nValues);
#endif
}

#define ACTS (t >= WRAP_FROM_T - 1e-9)

/* From WRAP_FROM_T on: WRAP_TERMINATE sets terminateSimulation after the step;
 * WRAP_EARLY_RETURN steps half the way and sets earlyReturn; WRAP_WARN_STEP returns
 * Warning after the step. */
fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h, fmi3Boolean no_set,
                      fmi3Boolean *event, fmi3Boolean *terminate, fmi3Boolean *early,
                      fmi3Float64 *last) {
#ifdef WRAP_EARLY_RETURN
    if (ACTS) {
        fmi3Status status = model_do_step(instance, t, h / 2, no_set, event, terminate, early,
                                          last);
        *early = fmi3True;
        return status;
    }
#endif
    fmi3Status status = model_do_step(instance, t, h, no_set, event, terminate, early, last);
#ifdef WRAP_TERMINATE
    if (ACTS) *terminate = fmi3True;
#endif
#ifdef WRAP_WARN_STEP
    if (ACTS && status == fmi3OK) return fmi3Warning;
#endif
    return status;
}
"""

FMI2_WRAPPER = r"""
#include "fmi2Functions.h"
#undef fmi2DoStep
#define fmi2DoStep model_do_step
#undef fmi2GetBooleanStatus
#define fmi2GetBooleanStatus model_get_boolean_status
#include "oscillator.c"
#undef fmi2DoStep
#undef fmi2GetBooleanStatus

/* From WRAP_FROM_T on, every step is discarded (not done) */
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean no_set) {
    return t >= WRAP_FROM_T - 1e-9 ? fmi2Discard : model_do_step(c, t, h, no_set);
}

/* WRAP_TERMINATED: fmi2Terminated is true; else the oscillator's own (not provided: Error) */
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
#ifdef WRAP_TERMINATED
    if (s == fmi2Terminated) {
        *value = fmi2True;
        return fmi2OK;
    }
#endif
    return model_get_boolean_status(c, s, value);
}
"""

FMI3_VARIANTS = {
    "terminate": ["-DWRAP_TERMINATE"],
    "early": ["-DWRAP_EARLY_RETURN"],
    "warn_step": ["-DWRAP_WARN_STEP"],
    "clamp": ["-DWRAP_CLAMP=5.0"],
}
FMI2_VARIANTS = {"fmi2_terminated": ["-DWRAP_TERMINATED"], "fmi2_discard": []}

TERMINATES = "asked to terminate the simulation in doStep at t=0.2 s"
RETURNS_EARLY = (
    "doStep at t=0.2 s returned early (earlyReturn, which the harness does not allow): "
    "the step was not completed"
)


def compile_fmu(folder: Path, wrapper: str, model: Path, flags: list[str], library: Path) -> None:
    """Compile ``wrapper`` (which includes ``model``'s source) into ``library``."""
    library.parent.mkdir(parents=True)
    source = folder / "wrapper.c"
    source.write_text(wrapper)
    command = ["gcc", "-std=c99", "-O2", "-shared", "-fPIC", "-Wall", "-Wextra"]
    command += ["-Wno-unused-parameter", f"-I{HEADERS}", f"-I{model.parent}"]
    command += [f"-DWRAP_FROM_T={FROM_T!r}", *flags, str(source), "-o", str(library), "-lm"]
    result = subprocess.run(command, capture_output=True, text=True)
    assert result.returncode == 0 and not result.stderr, result.stderr


def build(variant: str, folder: Path) -> Path:
    """``variant`` (of :data:`FMI3_VARIANTS` or :data:`FMI2_VARIANTS`) as ``.fmu``."""
    build_dir = folder / variant
    fmi3 = variant in FMI3_VARIANTS
    if fmi3:
        library = build_dir / "binaries" / fmpy.platform_tuple / (IDENTIFIER + ".so")
        compile_fmu(build_dir, FMI3_WRAPPER, SOURCE, FMI3_VARIANTS[variant], library)
        description = model_description("correct")
    else:
        name = MODEL_IDENTIFIER + fmpy.sharedLibraryExtension
        library = build_dir / "binaries" / fmpy.platform / name
        source = SOURCE_DIR / "oscillator.c"
        compile_fmu(build_dir, FMI2_WRAPPER, source, FMI2_VARIANTS[variant], library)
        description = (SOURCE_DIR / "modelDescription.xml").read_text()
    path = folder / f"{variant}.fmu"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as fmu:
        fmu.writestr("modelDescription.xml", description)
        fmu.write(library, library.relative_to(build_dir).as_posix())
    return path


@pytest.fixture(scope="module")
def specs(tmp_path_factory) -> dict[str, PlantSpec]:
    """Each variant's plant spec, by name (FMI 3.0: ``vanderpol``, FMI 2.0:
    ``oscillator``)."""
    folder = tmp_path_factory.mktemp("step_status")
    specs = {}
    for variant in FMI3_VARIANTS:
        data = plant_data(build(variant, folder), control_period=PERIOD)
        plant_file = write_plant(folder, data, f"{variant}.yaml")
        specs[variant] = load_plant_definition(plant_file).spec
    for variant in FMI2_VARIANTS:
        specs[variant] = oscillator_spec(build(variant, folder))
    return specs


def failure_after_four_steps(spec: PlantSpec, episodes: int = 2) -> list[str]:
    """The reason of the fifth step's failure (at ``FROM_T``) of each of ``episodes``
    episodes of one plant, its first four steps succeeding."""
    plant = FMUPlant(spec)
    reasons = []
    try:
        for _ in range(episodes):
            plant.reset(START)
            for _ in range(4):
                plant.step(np.zeros(1))
            with pytest.raises(PlantFailure) as failure:
                plant.step(np.zeros(1))
            reasons.append(failure.value.reason)
    finally:
        plant.close()
    return reasons


def test_a_request_to_terminate_ends_the_episode_with_a_failure_saying_when(specs):
    """FMI 3.0's terminateSimulation, after a step that returned OK, and FMI 2.0's Discard
    whose fmi2Terminated says so; an FMI 2.0 Discard without it stays a failed step. The
    next reset recovers the instance each time."""
    assert failure_after_four_steps(specs["terminate"]) == 2 * [
        f"FMU vanderpol: {TERMINATES} (FMI status 0)"
    ]
    assert failure_after_four_steps(specs["fmi2_terminated"]) == 2 * [
        f"FMU oscillator: {TERMINATES} (FMI status 2)"
    ]
    assert failure_after_four_steps(specs["fmi2_discard"]) == 2 * [
        "FMU oscillator: doStep at t=0.2 s returned FMI status 2"
    ]


def test_an_early_return_is_a_failed_step(specs):
    assert failure_after_four_steps(specs["early"]) == 2 * [f"FMU vanderpol: {RETURNS_EARLY}"]


def test_a_warning_is_counted_per_episode_and_logged_once_with_its_result_used(specs, caplog):
    """The clamping FMU: its Warning counts (from 0 at each reset), its own message and the
    harness's line are logged once, with their counts at close, and the state is that of
    the clamped input."""
    plant, reference = FMUPlant(specs["clamp"]), FMUPlant(specs["clamp"])
    with caplog.at_level(logging.WARNING, logger="benchmark.plants.fmu"):
        try:
            for _ in range(2):
                plant.reset(START)
                reference.reset(START)
                assert plant.warnings == 0
                for u in (3.0, 8.0, -7.0, 9.0):
                    state = plant.step(np.array([u]))
                    clamped = reference.step(np.array([min(max(u, -5.0), 5.0)]))
                    np.testing.assert_array_equal(state, clamped)
                assert plant.warnings == 3 and reference.warnings == 0
        finally:
            plant.close()
            reference.close()
    harness = "FMU vanderpol: setting the inputs returned FMI status 1 (Warning)"
    harness += "; its result is used"
    assert [record.getMessage() for record in caplog.records] == [
        "FMU ? [WARNING] input u = 8 clamped to 5",
        harness,
        "FMU ? [WARNING] input u = -7 clamped to -5",
        "FMU ? [WARNING] input u = 9 clamped to 5",
        "FMU ? [WARNING] input u = 8 clamped to 5 (2 times in all; shown once)",
        f"{harness} (6 times in all; shown once)",
        "FMU ? [WARNING] input u = -7 clamped to -5 (2 times in all; shown once)",
        "FMU ? [WARNING] input u = 9 clamped to 5 (2 times in all; shown once)",
    ]


SIZE, STEPS = 3, 8


def stepped(batch: PlantBatch) -> dict:
    """``SIZE`` instances from spread starts, stepped together ``STEPS`` times on seeded
    actions (a failed instance left out after its failure): every state, failure and
    warning count, and each instance's step count."""
    spec = batch.spec
    rng = np.random.default_rng(3)
    out: dict = {"states": [], "failures": [], "warnings": []}
    try:
        for i, plant in enumerate(batch.plants):
            plant.reset(START * (i + 1))
        failed: set[int] = set()
        for _ in range(STEPS):
            rows = np.array([i for i in range(SIZE) if i not in failed], dtype=np.int64)
            actions = rng.normal(0.0, 6.0, (len(rows), spec.n_action))
            disturbances = np.zeros((len(rows), len(spec.disturbance_names)))
            failures = batch.step(rows, actions, disturbances)
            failed |= set(failures)
            out["states"].append([p._state.tolist() for p in batch.plants])
            out["failures"].append(failures)
            out["warnings"].append([p.warnings for p in batch.plants])
            if len(failed) == SIZE:
                break
        out["steps"] = [plant._k for plant in batch.plants]
    finally:
        batch.close()
    return out


EXPECTED_FAILURE = {
    "terminate": f"FMU vanderpol: {TERMINATES} (FMI status 0)",
    "early": f"FMU vanderpol: {RETURNS_EARLY}",
    "fmi2_terminated": f"FMU oscillator: {TERMINATES} (FMI status 2)",
}


@pytest.mark.parametrize("variant", ["terminate", "early", "fmi2_terminated", "warn_step", "clamp"])
def test_the_compiled_loop_reports_what_the_instances_own_steps_do(variant, specs):
    spec = specs[variant]
    compiled = stepped(FMUPlantBatch(spec, SIZE))
    own = stepped(OwnPlants([FMUPlant(spec) for _ in range(SIZE)]))
    assert compiled == own  # bit for bit: the states as lists of floats
    if variant in EXPECTED_FAILURE:
        assert compiled["failures"][:4] == 4 * [{}]
        assert compiled["failures"][4] == dict.fromkeys(range(SIZE), EXPECTED_FAILURE[variant])
        assert compiled["steps"] == SIZE * [4]
    elif variant == "warn_step":
        assert compiled["warnings"] == [SIZE * [max(0, k - 3)] for k in range(STEPS)]
    else:
        assert compiled["failures"] == STEPS * [{}]
        assert sum(compiled["warnings"][-1]) > 0


def test_the_evaluation_gives_each_episode_its_plant_warnings_batched_and_alone(specs):
    """The clamping FMU warns at every step whose input is beyond ±5: each episode's row
    counts its own such steps (from 0 at each reset, also in a slot reused by a later
    episode), as its kept actions show, batched and one at a time alike."""
    definition = load_plant_definition(specs["clamp"].plant_file)
    plant = FMUPlant(definition.spec)
    try:
        design = design_for(definition, plant)
    finally:
        plant.close()
    plan = EvaluationPlan((), ("reset",), 3, 12, None, trajectories=3)

    def act_batch(observations: np.ndarray, slots: np.ndarray | None = None) -> np.ndarray:
        return np.where(observations[:, :1] < 0.0, 8.0, -3.0)

    batch = PlantEnvBatch(definition, size=2, one_run=True)
    env = PlantEnv(definition)
    try:
        rows, kept, _ = evaluate(batch, act_batch, design, plan, 0, 0)
        alone, _, _ = evaluate_one_by_one(env, lambda o: act_batch(o[None])[0], design, plan, 0, 0)
    finally:
        batch.close()
        env.close()
    clamped = [int(np.sum(np.abs(k["actions"]) > 5.0)) for k in kept]
    assert 0 < sum(clamped) < sum(len(k["actions"]) for k in kept)
    assert [r["plant_warnings"] for r in rows] == clamped
    assert [r["plant_warnings"] for r in alone] == clamped


class ClampedPushes:
    """A learner that pushes beyond the clamping FMU's ±5 on every third step and keeps
    its actions (the steps the FMU must warn at)."""

    def __init__(self) -> None:
        self.actions: list[float] = []

    def act(self, observation: np.ndarray, explore: bool = False) -> np.ndarray:
        self.actions.append(8.0 if len(self.actions) % 3 == 0 else -3.0)
        return np.array([self.actions[-1]])

    def observe(self, *transition) -> None:
        pass

    def update(self) -> dict[str, float]:
        return {}


def test_training_counts_the_plant_warnings_of_ended_episodes_and_the_one_under_way(specs):
    """Training of 23 steps in episodes of 10: two ended episodes and three steps of a
    third. The count after it (ended episodes plus the one under way) equals the steps
    whose action is beyond ±5 (one in three: 8 of 23), and the ended episodes' count
    those of their 20 steps (7)."""
    definition = load_plant_definition(specs["clamp"].plant_file)
    env = PlantEnv(definition, episode_steps=10)
    agent, stats = ClampedPushes(), TrainingStats()
    try:
        observation = start_episode(env, stats, seed=0)
        train(env, agent, observation, 23, stats)
        under_way = stats.warnings_so_far(env)
    finally:
        env.close()
    assert stats.episodes == 2 and len(agent.actions) == 23
    assert stats.plant_warnings == sum(abs(a) > 5 for a in agent.actions[:20]) == 7
    assert under_way == sum(abs(a) > 5 for a in agent.actions) == 8


def test_a_table_note_says_how_many_episodes_of_its_rows_met_plant_warnings():
    """Counted over the table's agents and conditions, cells without the count left out;
    training's calls once per agent and seed of the table's agents."""
    episodes = pd.DataFrame(
        {
            "agent": ["a", "a", "a", "a", "b", "a"],
            "condition": ["c", "c", "c", "c", "c", "hidden"],
            "plant_warnings": [0, 2, 3, np.nan, 7, 9],
        }
    )
    table = pd.DataFrame({"agent": ["a"], "condition": ["c"]})
    quiet_cells = pd.DataFrame({"agent": ["a"], "seed": [0], "train_plant_warnings": [0.0]})
    run = SimpleNamespace(name="x", episodes=episodes, table=table, cells=quiet_cells)
    assert warnings_notes([run])[0][0] == (
        "Plant warnings: 2 of 3 evaluation episodes met calls that the plant's simulator "
        "flagged as Warning, 5 in all (the episode rows' plant_warnings); their results "
        "were used"
    )
    cells = pd.DataFrame(
        {
            "agent": ["a", "a", "a", "b", "a"],
            "seed": [0, 0, 1, 0, 2],
            "condition": ["c", "hidden", "c", "c", "c"],
            "train_plant_warnings": [4.0, 4.0, 0.0, 50.0, np.nan],
        }
    )
    trained = SimpleNamespace(name="z", episodes=episodes.iloc[:0], table=table, cells=cells)
    assert warnings_notes([trained])[0][0] == (
        "Plant warnings: training met 4 calls that the plant's simulator flagged as Warning, "
        "in 1 of 2 cells (train_plant_warnings); their results were used"
    )
    both = SimpleNamespace(name="w", episodes=episodes, table=table, cells=cells)
    assert warnings_notes([both])[0][0].endswith(
        "5 in all (the episode rows' plant_warnings); training met 4 such calls, in 1 of 2 "
        "cells (train_plant_warnings); their results were used"
    )
    quiet = SimpleNamespace(
        name="y", episodes=episodes, table=table.assign(agent=["none"]), cells=cells
    )
    assert warnings_notes([quiet]) == []
