"""Certified invariance on the cart-pole's nonlinear step (``benchmark certify --model plant``).

Soundness first: every Taylor-model operation contains its function on random points of
random boxes; the cart-pole's Taylor model of one control period contains the real step
(the FMU's, and an independent vectorised NumPy RK4 written here) on random states of
random boxes, with either integrator (Hypothesis, derandomised). Then the certifier on
it: the LMI designed on the plant's own linearisation is certified on all of a small Ω
around the origin, and 10⁴ random states of every certified box, stepped (by the NumPy
RK4, and a share by the FMU), stay in Ω, as for a random PhyN policy; a policy with a
bump that pushes out of Ω is falsified there, its counterexamples re-stepped through the
FMU. Bad input: a plant without a bound model, a declared model that is not the plant's,
a training condition that draws the parameters.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.action_maps import Network, Policy
from agents.phyn import phyn_network
from benchmark.errors import UserInputError
from benchmark.plants.bundle import step_bounds_of
from benchmark.plants.cartpole.step_bounds import CartPoleStep
from benchmark.plants.linear_model import finite_difference_model
from benchmark.plants.plant_file import load_plant_definition, open_plant
from benchmark.run.certification import check_agreement, real_step, training_parameters
from benchmark.safety.certify import CERTIFIED, FALSIFIED, certify, levels, vertices
from benchmark.safety.lmi_design import design_safety
from benchmark.safety.plant_model import PlantModel
from benchmark.taylor import Taylor
from tests.test_cartpole_fmu import PARAMETERS, PERIOD
from tests.test_certify import BOX, FEATURES, FORCE, bump_policy

SMALL = 0.2
"""Ω scaled to this fraction of the design's: ``sᵀ (P / SMALL²) s ≤ 1``."""


def numpy_rk4(states: np.ndarray, force: np.ndarray, dist: np.ndarray, euler: bool = False):
    """An independent reference of the FMU's step (fmus/cartpole/cartpole.c), ``(N, 4)``."""
    p = PARAMETERS
    m_c, m_p, g, l = p["mass_cart"], p["mass_pole"], p["gravity"], p["length_pole"] / 2

    def f(s: np.ndarray) -> np.ndarray:
        _, v, th, om = s.T
        temp = (force + m_p * l * om**2 * np.sin(th) - p["friction_cart"] * v) / (m_c + m_p)
        acc = (g * np.sin(th) - np.cos(th) * temp - p["friction_pole"] * om / (m_p * l)) / (
            l * (4 / 3 - m_p * np.cos(th) ** 2 / (m_c + m_p))
        )
        x_acc = temp - m_p * l * acc * np.cos(th) / (m_c + m_p)
        return np.stack([v, x_acc + dist[:, 0], om, acc + dist[:, 1]], axis=1)

    if euler:
        return states + PERIOD * f(states)
    n = math.ceil(PERIOD / p["solver_step"] - 1e-9)
    dt, s = PERIOD / n, states
    for _ in range(n):
        k1 = f(s)
        k2 = f(s + dt / 2 * k1)
        k3 = f(s + dt / 2 * k2)
        k4 = f(s + dt * k3)
        s = s + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return s


@pytest.fixture(scope="module")
def plant():
    spec = load_plant_definition("cartpole").spec
    opened = open_plant(spec)
    yield opened
    opened.close()


@pytest.fixture(scope="module")
def enclosure(plant) -> CartPoleStep:
    return step_bounds_of(plant.spec)(plant.spec, plant.parameters())


@pytest.fixture(scope="module")
def design(plant):
    """The LMI on the FMU's own one-period linearisation at rest, action bound 15 N on Ω
    (the design's linear model, METHOD §3's, leaves out the cart's friction: on the real
    plant its closed loop grows ``sᵀPs`` by 1.24 at the origin, so no Ω of it is
    invariant)."""
    return design_safety(
        finite_difference_model(plant, np.zeros(4)), BOX, alpha=0.849, beta=1 / FORCE**2
    )


def lmi(design) -> Policy:
    return Policy("lmi", design.F, np.array([-FORCE]), np.array([FORCE]), np.ones(1))


def test_the_models_float_step_is_the_fmus(plant, enclosure):
    assert enclosure.substeps == 10 and not enclosure.euler
    rng = np.random.default_rng(0)
    states = rng.uniform(-1, 1, (50, 4)) * [1.0, 2.0, 0.8, 3.0]
    force, dist = rng.uniform(-15, 15, (50, 1)), rng.uniform(-2, 2, (50, 2))
    fmu = np.array([real_step(plant)(*row) for row in zip(states, force, dist, strict=True)])
    assert np.allclose(enclosure.step(states, force, dist), fmu, rtol=0, atol=1e-12)
    assert np.allclose(numpy_rk4(states, force[:, 0], dist), fmu, rtol=0, atol=1e-12)


boxes = st.tuples(
    st.lists(st.floats(-1, 1), min_size=7, max_size=7),
    st.lists(st.floats(0, 1), min_size=7, max_size=7),
    st.integers(0, 2**16),
)
CENTRE = np.array([1.0, 2.0, 0.8, 3.0, 10.0, 2.0, 2.0])
"""Scale of the boxes' centres: states, force, disturbances (the forces within the FMU's
±15 N, which it clips to)."""
HALF = np.array([0.2, 0.5, 0.2, 0.5, 5.0, 1.0, 1.0])


def _contained(taylor: list[Taylor], centre: np.ndarray, points: np.ndarray, exact: np.ndarray):
    for i, t in enumerate(taylor):
        linear = t.value[0] + (points - centre) @ t.gradient[0]
        assert np.all(np.abs(exact[:, i] - linear) <= t.remainder[0]), i


@settings(derandomize=True, max_examples=80, deadline=None)
@given(box=boxes, euler=st.booleans())
def test_the_taylor_model_contains_the_real_step_on_random_boxes(plant, box, euler):
    """On 2,000 random points and the 128 corners of a random box of ``(s, u, d)``:
    ``|f(x) − f₀ − g·(x − x̂)| ≤ r`` for the NumPy RK4, and on 20 of them for the FMU."""
    centre = np.array(box[0]) * CENTRE
    half = np.array(box[1]) * HALF
    step = CartPoleStep(**_physical(), period=PERIOD, substeps=10, euler=euler)
    taylor = step.enclose(centre[None], half[None])
    rng = np.random.default_rng(box[2])
    points = centre + np.vstack([rng.uniform(-1, 1, (2000, 7)), vertices(7)]) * half
    exact = numpy_rk4(points[:, :4], points[:, 4], points[:, 5:], euler)
    _contained(taylor, centre, points, exact)
    plant.set_parameters({"integrator": float(euler)})
    fmu = np.array([real_step(plant)(x[:4], x[4:5], x[5:]) for x in points[:20]])
    plant.set_parameters({"integrator": 0.0})
    _contained(taylor, centre, points[:20], fmu)


def _physical() -> dict[str, float]:
    """The FMU's default physical parameters (METHOD §3)."""
    names = ("mass_cart", "mass_pole", "length_pole", "friction_cart", "friction_pole")
    return {name: PARAMETERS[name] for name in (*names, "gravity")}


def _operands(box: tuple) -> tuple[list[Taylor], np.ndarray, np.ndarray]:
    centre, half = np.array(box[0][:2]) * 3, np.array(box[1][:2]) * 2
    points = centre + np.random.default_rng(box[2]).uniform(-1, 1, (500, 2)) * half
    return Taylor.inputs(centre[None], half[None]), centre, np.vstack([points, centre + half])


OPERATIONS = {
    "sum": (lambda x, y: x + 2.5 * y - 1.0, lambda x, y: x + 2.5 * y - 1.0),
    "product": (lambda x, y: x * y, lambda x, y: x * y),
    "square": (lambda x, y: (x - y).square(), lambda x, y: (x - y) ** 2),
    "sin": (lambda x, y: (x * y).sin(), lambda x, y: np.sin(x * y)),
    "cos": (lambda x, y: (x + y).cos(), lambda x, y: np.cos(x + y)),
    "quotient": (lambda x, y: x / (y.square() + 0.5), lambda x, y: x / (y**2 + 0.5)),
    "reciprocal": (lambda x, y: 1.0 / (x + 1.0), lambda x, y: 1 / (x + 1.0)),
}


@pytest.mark.parametrize("name", list(OPERATIONS))
@settings(derandomize=True, max_examples=150, deadline=None)
@given(box=boxes)
def test_each_taylor_operation_contains_its_function(name, box):
    taylor_op, function = OPERATIONS[name]
    (x, y), centre, points = _operands(box)
    result = taylor_op(x, y)
    exact = function(points[:, 0], points[:, 1])
    if not np.isfinite(result.remainder[0]):  # a range that meets 0: no enclosure claimed
        assert name in ("quotient", "reciprocal")
        return
    _contained([result], centre, points, exact[:, None])


def plant_model(enclosure, plant, bound: float = 0.0) -> PlantModel:
    return PlantModel(enclosure, real_step(plant), np.full(2, bound))


def _sampled_soundness(result, policy, model, P, rng, fmu_boxes: int, boxes: int = 0) -> int:
    """10⁴ random states of every certified box (with ``boxes``, of that many chosen at
    random), in Ω, stepped by the NumPy RK4 with random disturbances of the bound's
    corners, stay in Ω; 50 of them of ``fmu_boxes`` boxes stepped by the FMU too.
    Returns the boxes checked."""
    centre, half = result.boxes[CERTIFIED]
    assert len(centre) > 0
    corners = vertices(2) * model.disturbance
    chosen = rng.permutation(len(centre))[: boxes or len(centre)]
    for k, b in enumerate(chosen):
        states = centre[b] + rng.uniform(-1, 1, (10_000, 4)) * half[b]
        states = states[levels(states, P) <= 1.0]
        d = corners[rng.integers(0, len(corners), len(states))]
        actions = policy.actions(states)
        assert np.all(levels(numpy_rk4(states, actions[:, 0], d), P) <= 1.0)
        if k < fmu_boxes:
            assert np.all(levels(model.step(states[:50], actions[:50], d[:50]), P) <= 1.0)
    return len(chosen)


def test_lmi_is_certified_on_a_small_omega_of_the_nonlinear_plant(design, enclosure, plant):
    P = design.P / SMALL**2
    model = plant_model(enclosure, plant)
    result = certify(lmi(design), model, P, budget_s=math.inf)
    assert result.status == CERTIFIED and result.shares[CERTIFIED]["low"] == 1.0
    rng = np.random.default_rng(0)
    checked = _sampled_soundness(result, lmi(design), model, P, rng, fmu_boxes=20)
    assert checked == len(result.boxes[CERTIFIED][0]) > 100


def test_certified_boxes_of_a_random_phyn_policy_stay_in_omega(design, enclosure, plant):
    generator = torch.Generator().manual_seed(3)
    parity = np.array([-1, -1, -1, 1, -1])
    phyn = phyn_network(5, 1, [16, 16], 2, "tanh", "tanh", parity, -1, generator=generator)
    low, high = np.array([-FORCE]), np.array([FORCE])
    policy = Policy("phyn", design.F, low, high, np.array([1.0]), Network.of(phyn), FEATURES)
    P = design.P / SMALL**2
    model = plant_model(enclosure, plant, bound=0.05)
    result = certify(policy, model, P, budget_s=math.inf, falsified_depth=4, max_boxes=4_000)
    rng = np.random.default_rng(1)
    _sampled_soundness(result, policy, model, P, rng, fmu_boxes=10, boxes=200)
    for example in result.counterexamples:
        again = real_step(plant)(example.state, example.action, example.disturbance)
        assert levels(again, P) > 1.0


def test_a_bump_that_pushes_out_of_omega_is_falsified_and_re_stepped(design, enclosure, plant):
    P = design.P / SMALL**2
    centre = np.array([0.0, 0.0, 0.6 / math.sqrt(P[2, 2]), 0.0])
    width = 0.3 * centre[2]
    policy = bump_policy(design, centre, width, height=-60.0)
    model = plant_model(enclosure, plant)
    s = centre[None]
    assert levels(model.step(s, policy.actions(s), np.zeros((1, 2)))[0], P) > 1.0
    result = certify(policy, model, P, budget_s=math.inf, falsified_depth=8)
    assert result.status == FALSIFIED and result.counterexample_count > 0
    for example in result.counterexamples:
        assert np.abs(example.state - centre).sum() < width
        assert levels(example.state, P) <= 1.0
        again = real_step(plant)(example.state, example.action, example.disturbance)
        assert levels(again, P) == pytest.approx(example.level, rel=1e-12) and example.level > 1
    assert result.shares[CERTIFIED]["low"] > 0.5


def test_a_partial_certificate_is_never_certified(design, enclosure, plant):
    result = certify(lmi(design), plant_model(enclosure, plant), design.P, budget_s=1e-3)
    assert result.partial and result.status == "partial"


def test_a_counterexample_found_before_the_budget_ran_out_falsifies(design, enclosure, plant):
    """With a disturbance that pushes the origin itself out, the first box holds a
    counterexample; a clock that ticks once per box group stops the search after it,
    before any box is split to its falsified depth."""
    ticks = iter(range(100))
    model = plant_model(enclosure, plant, bound=50.0)
    result = certify(lmi(design), model, design.P, budget_s=1.5, clock=lambda: next(ticks))
    assert result.partial and result.counterexample_count == 0
    assert result.counterexamples and result.status == FALSIFIED
    example = result.counterexamples[0]
    again = real_step(plant)(example.state, example.action, example.disturbance)
    assert levels(again, design.P) > 1.0


def test_a_plant_without_a_bound_model_is_refused():
    spec = load_plant_definition("cartpole_motor").spec
    with pytest.raises(UserInputError, match="declares no bound model"):
        step_bounds_of(spec)


def test_a_declared_model_that_is_not_the_plants_step_is_refused(design, enclosure, plant):
    check_agreement(enclosure, real_step(plant), plant.spec, design.P, np.full(2, 2.0))
    heavier = replace(enclosure, mass_pole=2 * enclosure.mass_pole)
    with pytest.raises(UserInputError, match="its bound model of the step"):
        check_agreement(heavier, real_step(plant), plant.spec, design.P, np.full(2, 2.0))


def test_a_training_condition_that_draws_parameters_is_refused(tmp_path):
    from benchmark.run.scenario import load_scenario

    path = tmp_path / "drawn.yaml"
    path.write_text(
        "version: 1\nname: drawn\ndescription: d\nplant: cartpole\nagents: [{agent: lmi}]\n"
        "seeds: [0]\nbudget: {total_steps: 0, eval_interval: 1, smoke: {total_steps: 0, "
        "eval_interval: 1}}\ntrain: {variations: {parameters: {mass_pole: [0.2, 0.3], "
        "friction_cart: 4.0}}}\ntest: [{name: nominal}]\n"
    )
    scenario = load_scenario(path)
    with pytest.raises(UserInputError, match="train.variations.parameters.mass_pole"):
        training_parameters(scenario)


@pytest.mark.parametrize("plant, refused", [("cartpole", False), ("cartpole_motor", True)])
def test_the_certify_option_on_the_plant_model_needs_a_bound_model(tmp_path, plant, refused):
    from benchmark.run.certification import check_certifiable
    from benchmark.run.scenario import load_scenario

    path = tmp_path / f"{plant}.yaml"
    path.write_text(
        f"version: 1\nname: c\ndescription: c\nplant: {plant}\nagents: [{{agent: lmi}}]\n"
        "seeds: [0]\nbudget: {total_steps: 0, eval_interval: 1, smoke: {total_steps: 0, "
        "eval_interval: 1}}\ntest: [{name: nominal}]\n"
        "evaluation: {episodes: 1, certify: {model: plant}}\n"
    )
    scenario = load_scenario(path)
    if refused:
        with pytest.raises(UserInputError, match="declares no bound model"):
            check_certifiable(scenario)
    else:
        check_certifiable(scenario)


def test_the_enclosure_adds_the_fmus_rounding_margin(enclosure):
    """docs/metrics.md: every next-state component's remainder widened by
    1e-12 · (1 + |s'_i|) for the FMU's own rounding, over the Taylor model's own."""
    from benchmark.plants.cartpole.step_bounds import TAYLOR
    from benchmark.taylor import Taylor

    rng = np.random.default_rng(3)
    centre = rng.uniform(-1, 1, (20, 7)) * CENTRE
    half = rng.uniform(0, 1, (20, 7)) * HALF
    inputs = Taylor.inputs(centre, half)
    bare = enclosure._advance(inputs[:4], inputs[4], inputs[5:7], TAYLOR)
    for widened, t in zip(enclosure.enclose(centre, half), bare, strict=True):
        np.testing.assert_array_equal(widened.value, t.value)
        np.testing.assert_allclose(
            widened.remainder - t.remainder, 1e-12 * (1 + np.abs(t.value)), rtol=1e-3
        )


def test_the_step_factory_reads_integrator_and_solver_step_and_refuses_other_plants(plant):
    """The factory behind ``--model plant``: ``integrator: 1`` is one explicit Euler step
    (the authors' plant), against the Euler reference; a solver step longer than the
    period is one RK4 substep; a plant without the cart-pole's states, or parameters
    without gravity, is refused with the plant's file and the field named."""
    from benchmark.plants.cartpole.step_bounds import cartpole_step_bounds

    rng = np.random.default_rng(4)
    states = rng.uniform(-1, 1, (30, 4)) * [1.0, 2.0, 0.8, 3.0]
    force, dist = rng.uniform(-15, 15, (30, 1)), rng.uniform(-2, 2, (30, 2))
    euler = cartpole_step_bounds(plant.spec, {**plant.parameters(), "integrator": 1.0})
    assert euler.euler
    expected = numpy_rk4(states, force[:, 0], dist, euler=True)
    np.testing.assert_allclose(euler.step(states, force, dist), expected, rtol=0, atol=1e-12)
    long_step = {**plant.parameters(), "solver_step": 1.0}
    assert cartpole_step_bounds(plant.spec, long_step).substeps == 1
    parameters = {k: v for k, v in plant.parameters().items() if k != "gravity"}
    with pytest.raises(UserInputError, match=r"knowledge \(the cart-pole's step bounds.*gravity"):
        cartpole_step_bounds(plant.spec, parameters)
    other = load_plant_definition("quarter_car").spec
    with pytest.raises(UserInputError) as refused:
        cartpole_step_bounds(other, plant.parameters())
    message = str(refused.value)
    assert "quarter_car" in message
    assert "field 'knowledge (the cart-pole's step bounds, --model plant)': " in message
    assert f'found "states {other.state_names}, actions' in message
    assert f"expected the cart-pole FMU: states {plant.spec.state_names}" in message
