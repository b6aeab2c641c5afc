"""``benchmark certify RUN``: certificates of one-step invariance for a run's trained agents.

For every finished cell of the run, its agent (``cells/<key>.agent``, the last
checkpoint) is rebuilt on the run's safety design, its action map read
(:func:`agents.action_maps.policy_of`) and certified (:func:`benchmark.safety.
certify.certify`) on the chosen model; ``certificates/<key>.json`` is written atomically
and the figure ``plots/certificate_<key>`` drawn
(:func:`benchmark.report.certificates.plot_certificate`).

The models: ``linear``, the design's linear model with the plant's own disturbance
response ``E``; ``plant``, the plant's nonlinear one-period step
(:class:`~benchmark.safety.plant_model.PlantModel`), bounded by the model its plant
file's ``knowledge`` bundle declares (:func:`benchmark.plants.bundle.step_bounds_of`:
the cart-pole's RK4 map) and confirmed by the plant itself, with the plant's parameters
as the training condition sets them. Before certifying on it, the declared model's float
step is checked against the plant's on :data:`AGREEMENT_STATES` states of Ω's bounding
box, so that a plant file that names the wrong knowledge is refused, not certified.

The disturbance bound is the scenario's declared one: per disturbance input, the
largest over the training and test conditions of the Beta disturbance's ``scale`` plus
the push ``magnitude`` (``|2(Beta − Beta)| ≤ 2`` at scale 2), unless ``disturbance``
gives it. Every input is checked before any cell is certified: a run folder without a
manifest or an envelope Ω (``P`` positive definite), a model the plant lacks (or, for
``plant``, a training condition that draws its parameters), an agent without an action
map the certifier reads; each is a
:class:`~benchmark.errors.UserInputError`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from agents.action_maps import Policy, policy_of
from benchmark.config_file import vector_by_name
from benchmark.env.road_profile import RoadProfile
from benchmark.errors import UserInputError
from benchmark.plants.step_bounds import StepEnclosure
from benchmark.run_store import RunStore, write_json
from benchmark.safety.certify import LinearModel, StepModel, certify, vertices
from benchmark.safety.design import SafetyDesign
from benchmark.safety.plant_model import PlantModel, RealStep

MODELS = ("linear", "plant")
"""The models certified on (module docstring)."""
AGREEMENT_STATES = 64
"""States on which a declared step model must reproduce the plant's step."""
AGREEMENT_TOLERANCE = 1e-9
"""Largest difference of the two steps, relative to ``1 + |s'|``."""
BUDGET_S = 300.0
"""Default time budget per cell, seconds."""
DIFFERENCE_STEP = 1e-3
"""Step of the central differences of the plant's response to a disturbance."""


def check_certifiable(scenario: Any) -> None:
    """Raise unless every agent of the scenario has an action map :func:`policy_of`
    reads (scenario option ``evaluation.certify``, checked before the run starts)."""
    from agents.action_maps import NOT_CERTIFIABLE, certifiable
    from agents.registry import resolve_agent_class

    for index, entry in enumerate(scenario.file.agents):
        if not certifiable(resolve_agent_class(entry.agent)):
            raise UserInputError(
                scenario.source,
                field=f"agents[{index}].agent (with evaluation.certify)",
                found=entry.agent,
                expected=NOT_CERTIFIABLE,
            )
    if scenario.file.evaluation.certify.model == "plant":
        from benchmark.plants.bundle import step_bounds_of

        step_bounds_of(scenario.plant.spec)
        training_parameters(scenario)


def training_parameters(scenario: Any) -> dict[str, float]:
    """The plant parameters the training condition sets (``--model plant`` certifies on
    that plant); refused where it draws one from a range."""
    values = scenario.file.train.variations.parameters
    for name, value in values.items():
        if isinstance(value, tuple):
            raise UserInputError(
                scenario.source,
                field=f"train.variations.parameters.{name} (with --model plant)",
                found=list(value),
                expected="a fixed value: the plant model certifies one plant",
            )
    return {name: float(value) for name, value in values.items()}


def declared_disturbance(scenario: Any) -> np.ndarray:
    """``d̄`` ``(k,)``: per disturbance input, the largest Beta ``scale`` plus push
    ``magnitude`` times its ``duration_steps`` (pushes that overlap add up) plus ISO 8608
    road velocity bound (:attr:`RoadProfile.velocity_bound
    <benchmark.env.road_profile.RoadProfile.velocity_bound>`, of the road as the condition
    builds it: training's over a training episode, a test's over an evaluation episode)
    of the scenario's training and test conditions."""
    spec = scenario.plant.spec
    bound = np.zeros(len(spec.disturbance_names))
    conditions = [("train", scenario.file.train.variations)] + [
        (f"test.{t.name}", t.variations) for t in scenario.file.test_conditions
    ]
    for where, variations in conditions:
        total = np.zeros_like(bound)
        if variations.beta_disturbance is not None:
            total += abs(variations.beta_disturbance.scale)
        if variations.push is not None:
            # pushes that overlap add up: at most duration_steps of them at once
            total += variations.push.duration_steps * np.abs(
                vector_by_name(
                    variations.push.magnitude,
                    spec.disturbance_names,
                    0.0,
                    scenario.source,
                    f"{where}.variations.push.magnitude",
                )
            )
        road = variations.iso8608_road
        if road is not None:
            index = spec.disturbance_names.index(road.input) if road.input else 0
            steps = (
                scenario.train_episode_steps if where == "train" else scenario.eval_episode_steps
            )
            profile = RoadProfile(road, index, len(bound), spec.control_period, steps)
            total[index] += profile.velocity_bound
        bound = np.maximum(bound, total)
    return bound


def disturbance_map(plant: Any, set_point: np.ndarray, n_action: int, n_inputs: int) -> np.ndarray:
    """``E`` ``(n, k)``: central differences of the plant's one-period response to each
    disturbance input at the set point (action 0): the linear model's disturbance map
    (the model the linear certificate is about). Exact up to rounding for an Euler step
    in which the disturbance enters the equations linearly; for an RK4 step it enters
    through the stages, so ``E`` is the response's derivative at the set point."""
    columns = []
    for j in range(n_inputs):
        pushed = []
        for sign in (1.0, -1.0):
            plant.reset(set_point.copy())
            d = np.zeros(n_inputs)
            d[j] = sign * DIFFERENCE_STEP
            pushed.append(np.array(plant.step(np.zeros(n_action), d), dtype=np.float64))
        columns.append((pushed[0] - pushed[1]) / (2 * DIFFERENCE_STEP))
    return np.stack(columns, axis=1) if columns else np.zeros((len(set_point), 0))


def check_envelope(design: SafetyDesign, source: Path) -> None:
    """Raise unless ``P`` is symmetric positive definite (Ω bounded along every state)."""
    P = np.asarray(design.P, dtype=np.float64)
    if P.size and not np.isfinite(P).all():
        raise UserInputError(source, field="P", found="non-finite entries", expected="a finite P")
    eigenvalues = np.linalg.eigvalsh((P + P.T) / 2) if P.size else np.zeros(0)
    if not P.size or not eigenvalues.min() > 0:
        raise UserInputError(
            source,
            field="P",
            found="no envelope Ω (P zero, or not positive definite: Ω unbounded along a state)",
            expected="a design whose P is positive definite",
        )


def _store(run_dir: Path) -> tuple[RunStore, Any, SafetyDesign]:
    """The run's store, its scenario (checked unchanged since the run, but for the
    harness's sources) and its design."""
    from benchmark.run.fingerprint import PART_NAMES, fingerprint_of
    from benchmark.run.scenario import load_scenario

    store = RunStore(run_dir)
    if not (store.root / "manifest.json").is_file():
        raise UserInputError(
            run_dir, found="no manifest.json", expected="a run folder (results/<scenario>/<run-id>)"
        )
    manifest = store.manifest()
    scenario = load_scenario(manifest["source"], manifest["scenario"]["resolved_budget"]["name"])
    # the harness's own sources (this certifier among them) may have changed since the run
    changes = [
        c
        for c in fingerprint_of(scenario).changes_from(manifest)
        if c != PART_NAMES["harness_sources"]
    ]
    if changes:
        raise UserInputError(
            store.root / "manifest.json",
            field="fingerprint",
            found="changed since the run was made: " + "; ".join(changes),
            expected="the inputs the run was made with (its agents would be rebuilt on others)",
        )
    if not (store.root / "design.json").is_file():
        raise UserInputError(run_dir, found="no design.json", expected="a run with a safety design")
    design = store.design()
    check_envelope(design, store.root / "design.json")
    return store, scenario, design


def _linear_model(
    scenario: Any, design: SafetyDesign, env: Any, bound: np.ndarray, source: Path
) -> StepModel:
    spec = scenario.plant.spec
    model = design.model
    if model.state_names != spec.state_names or model.action_names != spec.action_names:
        raise UserInputError(
            source,
            field="model",
            found=f"linear model over {model.state_names} -> {model.action_names}",
            expected=f"a linear model over the plant's states {spec.state_names} and "
            f"actions {spec.action_names} (--model linear)",
        )
    E = disturbance_map(env.plant, env.set_point, spec.n_action, len(bound))
    return LinearModel(model.A, model.B, E, bound)


def real_step(plant: Any) -> RealStep:
    """The plant's one-period step from a given state: ``reset(s)``, then ``step(u, d)``."""

    def step(state: np.ndarray, action: np.ndarray, disturbance: np.ndarray) -> np.ndarray:
        plant.reset(np.asarray(state, dtype=np.float64))
        return np.array(plant.step(np.asarray(action), np.asarray(disturbance)), dtype=np.float64)

    return step


def check_agreement(
    enclosure: StepEnclosure, step: RealStep, spec: Any, P: np.ndarray, bound: np.ndarray
) -> None:
    """Raise unless the declared model's float step reproduces the plant's on
    :data:`AGREEMENT_STATES` states of Ω's bounding box, with actions across the actuator
    range and disturbances at the corners of their box (a fixed generator)."""
    from benchmark.plants.interface import plant_source

    rng = np.random.default_rng(0)
    extent = np.sqrt(np.diag(np.linalg.inv(P)))
    states = rng.uniform(-1.0, 1.0, (AGREEMENT_STATES, len(P))) * extent
    actions = rng.uniform(spec.action_low, spec.action_high, (AGREEMENT_STATES, spec.n_action))
    corners = vertices(len(bound)) * bound
    disturbances = corners[rng.integers(0, len(corners), AGREEMENT_STATES)]
    declared = enclosure.step(states, actions, disturbances)
    real = np.array([step(*row) for row in zip(states, actions, disturbances, strict=True)])
    gap = np.abs(declared - real) / (1.0 + np.abs(real))
    if not gap.max() <= AGREEMENT_TOLERANCE:
        worst = int(np.argmax(gap.max(axis=1)))
        raise UserInputError(
            plant_source(spec),
            field="knowledge (its bound model of the step, --model plant)",
            found=f"{enclosure.description}: s' = {declared[worst].tolist()} against the "
            f"plant's {real[worst].tolist()} from s = {states[worst].tolist()}, "
            f"u = {actions[worst].tolist()}",
            expected=f"a model of this plant's step (within {AGREEMENT_TOLERANCE:g} of 1 + |s'|)",
        )


def _plant_model(scenario: Any, design: SafetyDesign, env: Any, bound: np.ndarray) -> PlantModel:
    """The plant's step under the training condition's parameters, bounded by the model
    its knowledge bundle declares and checked against it (module docstring)."""
    from benchmark.plants.bundle import step_bounds_of

    spec = scenario.plant.spec
    factory = step_bounds_of(spec)
    env.plant.set_parameters(training_parameters(scenario))
    enclosure = factory(spec, env.plant.parameters())
    step = real_step(env.plant)
    check_agreement(enclosure, step, spec, design.P, bound)
    return PlantModel(enclosure, step, bound)


def selected_cells(
    store: RunStore, agents: list[str] | None = None, seeds: list[int] | None = None
) -> list[dict]:
    """The summaries of the finished cells whose agent is among ``agents`` and seed among
    ``seeds`` (None: any), in key order; raise for a name or seed no finished cell has."""
    cells = sorted(store.cell_meta(), key=lambda m: m["key"])
    for option, asked, field in (("--agents", agents, "agent"), ("--seeds", seeds, "seed")):
        present = sorted({meta[field] for meta in cells})
        unknown = [value for value in asked or [] if value not in present]
        if unknown:
            raise UserInputError(
                option,
                found=unknown,
                expected=f"some of the run's finished cells' {field}s {present}",
            )
    return [
        meta
        for meta in cells
        if (agents is None or meta["agent"] in agents) and (seeds is None or meta["seed"] in seeds)
    ]


def _policies(
    cells: list[dict], store: RunStore, scenario: Any, design: SafetyDesign, env: Any
) -> list[Policy]:
    """The action map of each cell's agent (``cells``: their summaries), in their order."""
    from agents.registry import make_agent
    from benchmark.run.training import agent_context

    entries = {a.name: a for a in scenario.file.agents}
    policies = []
    for meta in cells:
        entry = entries[meta["agent"]]
        agent = make_agent(entry.agent, agent_context(env, design, entry, meta["seed"], 1))
        if agent.trains:
            agent.load(store.cells / f"{meta['key']}.agent")
        policies.append(policy_of(agent, meta["key"]))
    return policies


@dataclass(frozen=True)
class Budget:
    """What one cell's branch and bound may spend: ``seconds`` of wall time, and at most
    ``boxes`` boxes bounded (None: no box limit; a box limit gives the same certificate on
    any machine and load, :func:`benchmark.safety.certify.certify`)."""

    seconds: float = BUDGET_S
    boxes: int | None = None


DEFAULT_BUDGET = Budget()
"""300 s a cell, no box limit (``benchmark certify``'s defaults)."""


def certify_run(
    run_dir: Path,
    model: str = "linear",
    budget: Budget = DEFAULT_BUDGET,
    disturbance: float | None = None,
    progress: bool = False,
    missing_only: bool = False,
    agents: list[str] | None = None,
    seeds: list[int] | None = None,
) -> list[Path]:
    """Certify every finished cell of ``run_dir`` (with ``missing_only``, those without
    a certificate; with ``agents`` or ``seeds``, those of these agents' labels or
    seeds) within ``budget`` each; return the certificates written."""
    from benchmark.env.plant_env import PlantEnv
    from benchmark.report.certificates import bound_folder, certificate_path

    if model not in MODELS:
        raise UserInputError("--model", found=model, expected=f"one of {MODELS}")
    if not budget.seconds > 0:
        raise UserInputError(
            "--budget-s", found=budget.seconds, expected="a positive number of seconds"
        )
    if budget.boxes is not None and not budget.boxes > 0:
        raise UserInputError(
            "--budget-boxes", found=budget.boxes, expected="a positive number of boxes"
        )
    if disturbance is not None and not (np.isfinite(disturbance) and disturbance >= 0):
        raise UserInputError("--disturbance", found=disturbance, expected="a finite bound >= 0")
    store, scenario, design = _store(Path(run_dir))
    if not store.finished():
        raise UserInputError(
            run_dir, found="no finished cells", expected="a run with a finished cell"
        )
    cells = selected_cells(store, agents, seeds)
    if not cells:
        raise UserInputError(
            "--agents, --seeds",
            found=f"no finished cell of agents {agents} and seeds {seeds}",
            expected="a selection that names a finished cell",
        )
    env = PlantEnv(scenario.plant, episode_steps=scenario.eval_episode_steps)
    try:
        env.reset(seed=0)
        spec = scenario.plant.spec
        bound = (
            declared_disturbance(scenario)
            if disturbance is None
            else np.full(len(spec.disturbance_names), float(disturbance))
        )
        if model == "plant":
            step_model: StepModel = _plant_model(scenario, design, env, bound)
        else:
            step_model = _linear_model(scenario, design, env, bound, store.root / "design.json")
        policies = _policies(cells, store, scenario, design, env)
        if model == "plant":
            _check_action_ranges(policies, spec)
        folder = (
            None
            if np.array_equal(bound, declared_disturbance(scenario))
            else (bound_folder(disturbance))
        )
        if missing_only:
            policies = [
                p for p in policies if not certificate_path(store, p.agent, model, folder).is_file()
            ]
        return [
            _certify_cell(
                store,
                scenario,
                design,
                policy,
                step_model,
                budget,
                progress,
                folder,
            )
            for policy in policies
        ]
    finally:
        env.close()


def _check_action_ranges(policies: list[Policy], spec: Any) -> None:
    """Raise unless every policy clips its action within the plant's actuator range (the
    plant model's input is the force the plant applies, which it clips to that range)."""
    for policy in policies:
        if np.any(policy.low < spec.action_low) or np.any(policy.high > spec.action_high):
            raise UserInputError(
                policy.agent,
                field="action bounds (--model plant)",
                found=f"[{policy.low.tolist()}, {policy.high.tolist()}]",
                expected=f"within the plant's actuator range [{spec.action_low.tolist()}, "
                f"{spec.action_high.tolist()}]",
            )


def _certify_cell(
    store: RunStore,
    scenario: Any,
    design: SafetyDesign,
    policy: Policy,
    step_model: StepModel,
    budget: Budget,
    progress: bool,
    bound: str | None,
) -> Path:
    """Certify one cell's policy; write its certificate and figure (in the folder
    ``bound`` of a bound other than the declared one, :func:`~benchmark.report.
    certificates.bound_folder`)."""
    from benchmark.report.certificates import certificate_path, plot_certificate

    started = time.perf_counter()
    result = certify(policy, step_model, design.P, budget_s=budget.seconds, max_boxes=budget.boxes)
    path = certificate_path(store, policy.agent, step_model.name, bound)
    names = list(scenario.plant.spec.disturbance_names)
    write_json(path, certificate_json(result, policy, step_model, design, names, budget))
    plot_certificate(store, policy.agent, result, design, scenario, step_model.name, bound)
    if progress:
        share = result.shares["certified"]["low"]
        failed = (
            f", {result.nonfinite_boxes} boxes with non-finite bounds (numerical failure)"
            if result.nonfinite_boxes
            else ""
        )
        print(
            f"{policy.agent} ({step_model.name}): {result.status}, certified {share:.2%} of "
            f"Ω, {result.explored} boxes{failed}, {time.perf_counter() - started:.1f} s"
        )
    return path


def certificate_json(
    result: Any,
    policy: Policy,
    model: StepModel,
    design: SafetyDesign,
    disturbance_names: list[str],
    budget: Budget,
) -> dict[str, Any]:
    """The certificate file's content (docs/metrics.md "Certified invariance")."""
    return {
        "cell": policy.agent,
        "status": result.status,
        "partial": result.partial,
        "model": model.name,
        "model_description": model.description,
        "disturbance_bound": dict(zip(disturbance_names, model.disturbance.tolist(), strict=True)),
        "state_names": list(design.model.state_names),
        "shares": result.shares,
        "certified_share": result.shares["certified"]["low"],
        "falsified_share": result.shares["falsified"]["high"],
        "undecided_share": result.shares["undecided"]["high"],
        "counterexample_count": result.counterexample_count,
        "counterexamples": [c.to_json() for c in result.counterexamples],
        "boxes": {s: len(c) for s, (c, _) in result.boxes.items()},
        "boxes_explored": result.explored,
        "nonfinite_boxes": result.nonfinite_boxes,
        "seconds": result.seconds,
        "budget_s": budget.seconds,
        "budget_boxes": budget.boxes,
    }
