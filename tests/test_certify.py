"""Certified one-step invariance (benchmark.safety.certify, .bounds, .policy).

Soundness first: the LMI controller is certified on all of Ω where the LMI proves it
(its action bound keeps the clip inactive), and still under a disturbance below the
bound its decay margin allows (computed here by the triangle inequality), and falsified
above the bound that pushes the origin itself out; every certified box of random
networks, sampled, stays in Ω; every counterexample, re-stepped, leaves Ω; a bump added
to the LMI gain in one box is found there; each relaxation contains its function on
random points of random intervals (Hypothesis, derandomised).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from agents.action_maps import Features, Layer, Network, Policy, policy_of
from agents.phyn import mlp_network, phyn_network
from benchmark.cli import main
from benchmark.errors import EXIT_USER_ERROR, UserInputError
from benchmark.plants.cartpole.linear_model import cartpole_linear_model
from benchmark.run.certification import check_envelope
from benchmark.safety import bounds
from benchmark.safety.certify import (
    CERTIFIED,
    FALSIFIED,
    LinearModel,
    certify,
    levels,
    omega_volume,
    omega_volume_exact,
)
from benchmark.safety.lmi_design import design_safety

DT = 1 / 30
FORCE = 15.0
PARAMS = {"mass_cart": 0.94, "mass_pole": 0.23, "length_pole": 0.64, "gravity": 9.8}
BOX = {"x": 0.9, "x_dot": 100.0, "theta": 0.8, "theta_dot": 100.0}
# the velocities receive the disturbance accelerations over one Euler period
E = np.array([[0.0, 0.0], [DT, 0.0], [0.0, 0.0], [0.0, DT]])
FEATURES = Features(
    source=np.array([0, 1, 2, 2, 3]),
    divisor=np.array([5.0, 20.0, 1.0, 1.0, 40.0]),
    kinds=("linear", "linear", "sin", "cos", "linear"),
)


@pytest.fixture(scope="module")
def design():
    """The authors' LMI on the cart-pole model, with an action bound 1/β = 15² so that
    ``|F s| ≤ 15 N`` on Ω: the clip never acts there and the LMI's decay is the loop's."""
    return design_safety(cartpole_linear_model(PARAMS, DT), BOX, alpha=0.849, beta=1 / FORCE**2)


def lmi(design) -> Policy:
    return Policy("lmi", design.F, np.array([-FORCE]), np.array([FORCE]), np.ones(1))


def model(design, bound: float) -> LinearModel:
    return LinearModel(design.model.A, design.model.B, E, np.full(2, bound))


def worst_disturbance_norm(P: np.ndarray) -> float:
    """``max_σ ‖E σ‖_P`` over the corners σ of the unit disturbance box."""
    return max(math.sqrt(levels(E @ np.array(s), P)) for s in itertools.product((-1, 1), repeat=2))


def restep(policy: Policy, step: LinearModel, example, P: np.ndarray) -> float:
    """``s'ᵀPs'`` of a counterexample's state and disturbance, stepped again."""
    s = np.asarray(example.state)[None]
    nxt = step.step(s, policy.actions(s), np.asarray(example.disturbance)[None])
    return float(levels(nxt[0], P))


def test_lmi_is_certified_on_all_of_omega_without_disturbance(design):
    assert math.sqrt((design.F @ np.linalg.inv(design.P) @ design.F.T).item()) <= FORCE + 1e-6
    result = certify(lmi(design), model(design, 0.0), design.P, budget_s=math.inf)
    assert result.status == CERTIFIED
    assert result.shares[CERTIFIED] == {"low": 1.0, "high": 1.0}
    assert result.counterexample_count == 0


def test_lmi_certificate_holds_below_the_decay_margin_and_fails_above(design):
    """``‖Ā s + E d‖_P ≤ √α ‖s‖_P + ‖E d‖_P ≤ √α + d̄ max_σ ‖Eσ‖_P``: invariant for
    ``d̄ ≤ (1 − √α) / max_σ ‖Eσ‖_P`` (α with the design's check tolerance). At ``s = 0``,
    ``s' = E d`` leaves Ω once ``d̄ > 1 / max_σ ‖Eσ‖_P``."""
    norm = worst_disturbance_norm(design.P)
    margin = (1 - math.sqrt(design.alpha + 1e-6)) / norm
    assert 0.5 < margin < 1.0  # about 0.77 m/s²: a real test of the bound, not of zero
    held = certify(lmi(design), model(design, 0.6 * margin), design.P, budget_s=math.inf)
    assert held.status == CERTIFIED and held.shares[CERTIFIED]["low"] == 1.0
    step = model(design, 1.2 / norm)
    broken = certify(lmi(design), step, design.P, budget_s=math.inf, falsified_depth=4)
    assert broken.status == FALSIFIED and broken.counterexample_count > 0
    for example in broken.counterexamples:
        assert levels(example.state, design.P) <= 1.0
        assert restep(lmi(design), step, example, design.P) > 1.0
        assert example.level == pytest.approx(
            restep(lmi(design), step, example, design.P), rel=1e-12
        )


def bump_policy(design, centre: np.ndarray, width: float, height: float) -> Policy:
    """``clip(F s + height · relu(1 − Σ|s_i − centre_i| / width))``: the LMI's action
    with a bump of ``height`` newtons in an L1 ball around ``centre``."""
    n = len(centre)
    first = np.vstack([np.eye(n), -np.eye(n)]) / width
    layers = (
        Layer(first, np.concatenate([-centre, centre]) / width, "relu"),
        Layer(-np.ones((1, 2 * n)), np.ones(1), "relu"),
    )
    network = Network(tuple((i,) for i in range(n)), layers, None)
    identity = Features(np.arange(n), np.ones(n), ("linear",) * n)
    return Policy(
        "bump", design.F, np.array([-FORCE]), np.array([FORCE]), np.array([height]),
        network, identity,
    )  # fmt: skip


def test_a_bump_that_pushes_out_of_omega_is_falsified_there(design):
    # on the θ axis at level 0.36; the bump pushes the force to −15 N there
    centre = np.array([0.0, 0.0, 0.6 / math.sqrt(design.P[2, 2]), 0.0])
    width = 0.3 * centre[2]
    policy = bump_policy(design, centre, width, height=-60.0)
    step = model(design, 0.0)
    s = centre[None]
    assert levels(centre, design.P) < 1.0
    assert levels(step.step(s, policy.actions(s), np.zeros((1, 2)))[0], design.P) > 1.0
    result = certify(policy, step, design.P, budget_s=math.inf, falsified_depth=8)
    assert result.status == FALSIFIED
    for example in result.counterexamples:
        assert np.abs(example.state - centre).sum() < width  # inside the bump only
        assert restep(policy, step, example, design.P) > 1.0
    assert result.shares[CERTIFIED]["low"] > 0.5


def random_policies(design) -> list[Policy]:
    """A PhyN actor (odd, order 2, tanh, as phydrl's) and a ReLU MLP (as drl's), random
    weights, with phydrl's and drl's action maps."""
    generator = torch.Generator().manual_seed(3)
    parity = np.array([-1, -1, -1, 1, -1])
    phyn = phyn_network(5, 1, [16, 16], 2, "tanh", "tanh", parity, -1, generator=generator)
    mlp = mlp_network(5, 1, [16, 16], "relu", "tanh", generator=generator)
    low, high = np.array([-FORCE]), np.array([FORCE])
    return [
        Policy("phyn", design.F, low, high, np.array([5.0]), Network.of(phyn), FEATURES),
        Policy("mlp", np.zeros((1, 4)), low, high, np.array([15.0]), Network.of(mlp), FEATURES),
    ]


@pytest.mark.parametrize("index", [0, 1])
def test_certified_boxes_of_random_networks_stay_in_omega_when_sampled(design, index):
    policy = random_policies(design)[index]
    step = model(design, 0.3)
    result = certify(policy, step, design.P, budget_s=math.inf, falsified_depth=6, max_boxes=20_000)
    centre, half = result.boxes[CERTIFIED]
    assert len(centre) > 0
    rng = np.random.default_rng(0)
    chosen = rng.choice(len(centre), size=min(20, len(centre)), replace=False)
    corners = np.array(list(itertools.product((-0.3, 0.3), repeat=2)))
    for b in chosen:
        states = centre[b] + rng.uniform(-1, 1, (10_000, 4)) * half[b]
        states = states[levels(states, design.P) <= 1.0]
        d = corners[rng.integers(0, 4, len(states))]
        nxt = step.step(states, policy.actions(states), d)
        assert np.all(levels(nxt, design.P) <= 1.0)
    for example in result.counterexamples:
        assert restep(policy, step, example, design.P) > 1.0


def test_volume_bounds_contain_the_exact_volume_of_omega():
    P = np.diag([1.0, 4.0, 0.25, 2.0])
    extent = np.sqrt(np.diag(np.linalg.inv(P)))
    exact = omega_volume_exact(P)
    assert exact == pytest.approx(math.pi**2 / 2 / math.sqrt(2.0))
    coarse = omega_volume(np.zeros((1, 4)), extent[None], P, depth=3)
    fine = omega_volume(np.zeros((1, 4)), extent[None], P, depth=4)
    assert coarse[0][0] <= fine[0][0] <= exact <= fine[1][0] <= coarse[1][0]
    assert fine[0][0] > 0.5 * exact and fine[1][0] < 1.6 * exact
    # the unit ball of R⁴: π²/2
    assert omega_volume_exact(np.eye(4)) == pytest.approx(math.pi**2 / 2)


intervals = st.tuples(st.floats(-4, 4, allow_nan=False), st.floats(0, 3, allow_nan=False)).map(
    lambda t: (t[0], t[0] + t[1])
)
RELAXATIONS = {
    "relu": (bounds.relu_relaxation, lambda z: np.maximum(z, 0.0)),
    "tanh": (bounds.tanh_relaxation, np.tanh),
    "identity": (bounds.identity_relaxation, lambda z: z),
    "sin": (bounds.sin_relaxation, np.sin),
    "cos": (bounds.cos_relaxation, np.cos),
    "square": (bounds.square_relaxation, np.square),
    "clip": (
        lambda lo, hi: bounds.clip_relaxation(lo, hi, np.array([-1.0]), np.array([1.5])),
        lambda z: np.clip(z, -1.0, 1.5),
    ),
}


@pytest.mark.parametrize("name", list(RELAXATIONS))
@settings(derandomize=True, max_examples=200, deadline=None)
@given(interval=intervals, seed=st.integers(0, 2**16))
def test_each_relaxation_contains_its_function(name, interval, seed):
    relax, function = RELAXATIONS[name]
    lo, hi = np.array([interval[0]]), np.array([interval[1]])
    a_low, b_low, a_up, b_up = relax(lo, hi)
    z = np.concatenate([lo, hi, np.random.default_rng(seed).uniform(lo, hi, 200)])
    value = function(z)
    assert np.all(a_low * z + b_low <= value)
    assert np.all(value <= a_up * z + b_up)


@settings(derandomize=True, max_examples=60, deadline=None)
@given(
    centre=st.lists(st.floats(-1, 1), min_size=4, max_size=4),
    half=st.lists(st.floats(0, 0.5), min_size=4, max_size=4),
    index=st.integers(0, 1),
)
def test_network_and_product_bounds_contain_the_outputs(design, centre, half, index):
    """Through every layer type of the agents' actors (features with sin and cos, the
    PhyN's products and squares, linear, tanh, ReLU, scale, clip) the bounds hold."""
    policy = random_policies(design)[index]
    c = np.array(centre)[None] * [0.7, 3.0, 0.8, 5.0]
    h = np.array(half)[None] * [0.7, 3.0, 0.8, 5.0]
    states = c + np.random.default_rng(1).uniform(-1, 1, (500, 4)) * h
    states = np.vstack([states, c + h, c - h])
    for got, value in (
        (policy.action_bounds(c, h), policy.actions(states)),
        (
            bounds.product_bounds(*(
                FEATURES.bounds(bounds.AffineBounds.of_input(c, h)).columns([k]) for k in (0, 3)
            )),
            (FEATURES.values(states)[:, [0]] * FEATURES.values(states)[:, [3]]),
        ),
    ):  # fmt: skip
        lower = states @ got.lower_coef[0] + got.lower_off[0]
        upper = states @ got.upper_coef[0] + got.upper_off[0]
        assert np.all(lower <= value + 1e-9) and np.all(value <= upper + 1e-9)


def test_policy_of_refuses_an_agent_without_an_action_map():
    from agents.api import Agent

    class Other(Agent):
        name = "other"

        def act(self, observation: np.ndarray, explore: bool) -> np.ndarray:
            return np.zeros(1)

    with pytest.raises(UserInputError, match="deterministic action map"):
        policy_of(Other.__new__(Other), "other__seed0")


def test_a_run_without_omega_or_manifest_is_refused(design, tmp_path, capsys):
    from dataclasses import replace

    with pytest.raises(UserInputError, match="no envelope"):
        check_envelope(replace(design, P=np.zeros((4, 4))), tmp_path / "design.json")
    assert main(["certify", str(tmp_path)]) == EXIT_USER_ERROR
    assert "manifest.json" in capsys.readouterr().err
    assert not any(tmp_path.iterdir())


def _scenario_file(tmp_path, agents: str, certify: str) -> str:
    text = (
        "version: 1\nname: cert\ndescription: certify\nplant: cartpole\n"
        f"agents: {agents}\nseeds: [0]\nbudget: {{total_steps: 0, eval_interval: 1, "
        "smoke: {total_steps: 0, eval_interval: 1}}\n"
        f"test: [{{name: nominal}}]\nevaluation: {{episodes: 1{certify}}}\n"
    )
    path = tmp_path / f"cert{len(certify)}.yaml"
    path.write_text(text)
    return str(path)


def test_the_certify_option_leaves_the_fingerprint_and_refuses_wrappers(tmp_path):
    from benchmark.run.certification import check_certifiable
    from benchmark.run.fingerprint import fingerprint_of
    from benchmark.run.scenario import load_scenario

    plain = load_scenario(_scenario_file(tmp_path, "[{agent: lmi}]", ""))
    asked = load_scenario(_scenario_file(tmp_path, "[{agent: lmi}]", ", certify: {model: linear}"))
    assert asked.file.evaluation.certify is not None
    assert fingerprint_of(asked).digest == fingerprint_of(plain).digest
    check_certifiable(asked)
    wrapped = "[{agent: simplex, options: {inner: {agent: lmi}}}]"
    with pytest.raises(UserInputError, match="agents\\[0\\]"):
        check_certifiable(load_scenario(_scenario_file(tmp_path, wrapped, ", certify: {}")))


def test_level_bound_holds_on_sampled_states_of_box_and_omega(design):
    """The S-procedure bound of ``max ‖M s + c‖²_P`` over ``box ∩ Ω``, against the
    largest value on 20 000 sampled states of each box that lie in Ω."""
    from benchmark.safety.certify import level_bound

    rng = np.random.default_rng(5)
    extent = np.sqrt(np.diag(np.linalg.inv(design.P)))
    centre = rng.uniform(-0.7, 0.7, (40, 4)) * extent
    half = rng.uniform(0.05, 0.5, (40, 4)) * extent
    M = design.A_bar[None, None] + rng.normal(0, 0.3, (40, 2, 4, 4))
    c = rng.normal(0, 0.05, (40, 2, 4))
    bound = level_bound(M, c, centre, half, design.P)
    for b in range(40):
        states = centre[b] + rng.uniform(-1, 1, (20_000, 4)) * half[b]
        states = states[levels(states, design.P) <= 1.0]
        if len(states):
            nxt = np.einsum("vij,kj->vki", M[b], states) + c[b][:, None]
            assert levels(nxt, design.P).max() <= bound[b] + 1e-9


def _cells(tmp_path, keys: list[tuple[str, int]]):
    from benchmark.run_store import RunStore

    store = RunStore(tmp_path)
    store.cells.mkdir()
    for agent, seed in keys:
        key = f"{agent}__seed{seed}"
        (store.cells / f"{key}.json").write_text(
            f'{{"key": "{key}", "agent": "{agent}", "seed": {seed}}}'
        )
    return store


def test_certify_selects_cells_by_agent_and_seed_and_refuses_unknown_ones(tmp_path, capsys):
    from benchmark.run.certification import selected_cells

    store = _cells(tmp_path, [(a, k) for a in ("lmi_Fs", "drl", "phydrl") for k in (0, 1, 2)])
    keys = [m["key"] for m in selected_cells(store, ["phydrl", "lmi_Fs"], [2, 0])]
    assert keys == ["lmi_Fs__seed0", "lmi_Fs__seed2", "phydrl__seed0", "phydrl__seed2"]
    assert len(selected_cells(store)) == 9
    assert [m["key"] for m in selected_cells(store, seeds=[1])] == [
        f"{a}__seed1" for a in ("drl", "lmi_Fs", "phydrl")
    ]
    with pytest.raises(UserInputError, match=r"--agents: found \['lmi'\].*'drl', 'lmi_Fs'"):
        selected_cells(store, ["lmi", "drl"])
    with pytest.raises(UserInputError, match=r"--seeds: found \[3\].*\[0, 1, 2\]"):
        selected_cells(store, seeds=[0, 3])
    assert main(["certify", str(tmp_path), "--seeds", "0,one"]) == EXIT_USER_ERROR
    err = capsys.readouterr().err
    assert "--seeds" in err and "'0,one'" in err and "integers" in err


def test_a_certificate_at_another_bound_is_kept_beside_the_declared_one(tmp_path):
    """``--disturbance D`` writes ``certificates/disturbance-D/``; the declared bound's
    certificate (the tables' column) is left as it was, and the page lists both."""
    import json

    import pandas as pd

    from benchmark.report.results_page import _certificates_text
    from benchmark.run_store import RunStore

    scenario = tmp_path / "bounds.yaml"
    scenario.write_text(
        "version: 1\nname: bounds\ndescription: bounds\nplant: cartpole\n"
        "agents: [{agent: lmi}]\nseeds: [0]\nbudget: {total_steps: 0, eval_interval: 1, "
        "smoke: {total_steps: 0, eval_interval: 1}}\n"
        "train: {variations: {beta_disturbance: {scale: 1.5}}}\n"
        "test: [{name: nominal}]\nevaluation: {episodes: 1}\n"
    )
    run = tmp_path / "run"
    assert main(["run", str(scenario), "--run-dir", str(run), "--workers", "1", "--quiet"]) == 0
    assert main(["certify", str(run), "--budget-s", "1"]) == 0
    declared = run / "certificates" / "lmi__seed0.json"
    first = declared.read_bytes()
    assert json.loads(first)["disturbance_bound"] == {"dist_x_acc": 1.5, "dist_theta_acc": 1.5}
    assert main(["certify", str(run), "--budget-s", "1", "--disturbance", "0"]) == 0
    other = run / "certificates" / "disturbance-0.0" / "lmi__seed0.json"
    assert json.loads(other.read_text())["disturbance_bound"] == {
        "dist_x_acc": 0.0,
        "dist_theta_acc": 0.0,
    }
    assert declared.read_bytes() == first
    assert (run / "plots" / "certificate_disturbance-0.0_lmi__seed0.png").is_file()
    assert main(["certify", str(run), "--budget-s", "1", "--disturbance", "1.5"]) == 0
    folder = run / "certificates"
    assert sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*.json")) == [
        "disturbance-0.0/lmi__seed0.json",
        "lmi__seed0.json",
    ]
    assert main(["tables", str(run)]) == 0
    table = pd.read_csv(run / "table.csv")
    assert (
        table["certified_share_mean"].iloc[0] == json.loads(declared.read_text())["certified_share"]
    )
    text = _certificates_text(RunStore(run))
    assert "dist_theta_acc 1.5, dist_x_acc 1.5" in text and "dist_theta_acc 0, dist_x_acc 0" in text


def test_level_upper_is_the_largest_level_of_a_corner(design):
    """``level_upper``'s two products against each box's 16 corners stepped one by one."""
    from benchmark.safety.certify import level_upper

    rng = np.random.default_rng(11)
    centre = rng.normal(0, 0.5, (300, 4))
    half = rng.uniform(0, 0.4, (300, 4))
    expected = [
        max(float(corner @ design.P @ corner) for corner in c + np.array(signs) * h)
        for c, h in zip(centre, half, strict=True)
        for signs in [list(itertools.product((-1, 1), repeat=4))]
    ]
    np.testing.assert_allclose(level_upper(centre, half, design.P), expected, rtol=1e-12)


def test_a_box_budget_ends_the_search_at_the_same_box_whatever_the_clock(design):
    """``max_boxes`` (``--budget-boxes``): the search stops once that many boxes are
    bounded, within one batch, with the same boxes and shares under a clock that never
    runs out and under a real one."""
    from benchmark.safety.certify import BATCH

    step = model(design, 0.3)
    frozen = certify(lmi(design), step, design.P, budget_s=1e9, max_boxes=300, clock=lambda: 0.0)
    timed = certify(lmi(design), step, design.P, budget_s=1e9, max_boxes=300)
    assert frozen.partial and frozen.status != CERTIFIED
    assert 300 <= frozen.explored < 300 + BATCH
    assert timed.explored == frozen.explored and timed.shares == frozen.shares
    for status, (centre, half) in frozen.boxes.items():
        np.testing.assert_array_equal(centre, timed.boxes[status][0])
        np.testing.assert_array_equal(half, timed.boxes[status][1])


def test_a_diverged_network_leaves_omega_undecided_and_counted(design):
    # NaN, inf and 1e308 in one first-layer weight: the action's bounds are not finite
    # on any box, so no box is certified or falsified; each is counted, none is split
    net = Network.of(
        mlp_network(5, 1, [8], "relu", "tanh", generator=torch.Generator().manual_seed(0))
    )
    for bad in (math.nan, math.inf, 1e308):
        weight = net.layers[0].weight.copy()
        weight[0, 0] = bad
        layers = (Layer(weight, net.layers[0].bias, "relu"), *net.layers[1:])
        policy = Policy("p", design.F, np.array([-FORCE]), np.array([FORCE]), np.array([5.0]),
                        Network(net.terms, layers, None), FEATURES)  # fmt: skip
        with np.errstate(all="ignore"):
            result = certify(policy, model(design, 0.0), design.P, budget_s=30, max_boxes=500)
        assert result.status == "undecided" and result.nonfinite_boxes >= 1
        assert result.shares[CERTIFIED]["low"] == 0.0 and not result.counterexamples
        assert result.explored == result.nonfinite_boxes  # left as they were, not split


def test_a_non_finite_envelope_is_refused(design, tmp_path):
    class Design:
        P = np.diag([1.0, 2.0])

    for bad in (math.nan, math.inf):
        Design.P = np.diag([1.0, 2.0])
        Design.P[0, 1] = Design.P[1, 0] = bad
        with pytest.raises(UserInputError, match="non-finite"):
            check_envelope(Design, tmp_path / "design.json")
        with pytest.raises(ValueError, match="non-finite"):
            certify(lmi(design), model(design, 0.0), Design.P, budget_s=5)


def test_the_declared_bound_counts_overlapping_pushes_and_each_road_as_built(tmp_path):
    from benchmark.env.road_profile import RoadProfile
    from benchmark.run.certification import declared_disturbance
    from benchmark.run.scenario import load_scenario

    # drone_wind: pushes of 2 for 25 steps in training, of 6 for 50 steps in two tests,
    # at a Poisson rate; overlapping pushes add up (Push.reset), so up to 50 · 6 = 300
    assert declared_disturbance(load_scenario("drone_wind")).tolist() == [300.0]
    # a class B road trained over 8,000-step episodes and tested over 200: the road's
    # bound (the sum over its waves of the most each holds over a period) grows with
    # the stretch it is drawn for, and the training road is drawn for 8,000 steps
    file = tmp_path / "road.yaml"
    file.write_text(
        "version: 1\nname: road\ndescription: a road\nplant: quarter_car\n"
        "agents: [{agent: lmi}]\nseeds: [0]\nbudget: {total_steps: 0, eval_interval: 1, "
        "smoke: {total_steps: 0, eval_interval: 1, eval_episodes: 1}}\n"
        "train: {episode_steps: 8000, variations: {iso8608_road: {road_class: B, speed: 20.0}}}\n"
        "test: [{name: road_B, variations: {iso8608_road: {road_class: B, speed: 20.0}}}]\n"
        "evaluation: {episode_steps: 200, episodes: 1}\n"
    )
    scenario = load_scenario(file)
    spec = scenario.plant.spec
    road = scenario.file.train.variations.iso8608_road
    index = spec.disturbance_names.index(road.input) if road.input else 0
    k = len(spec.disturbance_names)
    over = {
        n: RoadProfile(road, index, k, spec.control_period, n).velocity_bound for n in (8000, 200)
    }
    assert over[8000] > over[200]
    assert declared_disturbance(scenario)[index] == over[8000]


@pytest.mark.parametrize("kind", ["phyn_known", "phyn", "mlp"])
def test_the_action_bounds_cover_the_agents_float32_forward(kind):
    """The agent computes its actor in float32 (features cast, then torch's products,
    sums and tanh); the certifier bounds the real-valued network. The bound on the gap
    (Higham's γ_k for each dot product, u for each monomial factor, 4 ulps for tanh)
    holds on 100,000 sampled states of a box, at the initial weights and with every
    weight 30 times larger, and at the initial weights it is below 1e-3 of the action."""
    from benchmark.plants.knowledge import KnowledgeSpec
    from benchmark.safety.bounds import AffineBounds

    knowledge = KnowledgeSpec(
        "cartpole", ("x", "x_dot", "theta", "theta_dot"), np.array([5.0, 20.0, 1.0, 40.0]),
        angles=(2,),
    )  # fmt: skip
    features = Features.of(knowledge)
    gen = np.random.default_rng(3)
    centre, half = np.array([[0.1, 0.5, 0.2, -1.0]]), np.array([[0.3, 1.0, 0.3, 2.0]])
    states = centre + half * gen.uniform(-1, 1, (100_000, 4))
    for gain in (1.0, 30.0):
        torch_gen = torch.Generator().manual_seed(0)
        if kind == "mlp":
            net = mlp_network(5, 1, [128, 128, 128], "relu", "tanh", generator=torch_gen)
        else:
            known = gen.normal(0, 0.3, (1, 20)) if kind == "phyn_known" else None
            net = phyn_network(5, 1, [64, 64], 2, "tanh", "tanh", known=known, generator=torch_gen)
        with torch.no_grad():
            for parameter in net.parameters():
                parameter.mul_(gain)
        network = Network.of(net)
        _, bound = network.bounds_and_float32_error(
            features.bounds(AffineBounds.of_input(centre, half))
        )
        exact = network.forward(features.values(states))
        with torch.no_grad():
            agent = net(torch.from_numpy(knowledge.features(states))).numpy().astype(np.float64)
        assert np.abs(agent - exact).max() <= bound.min()
        if gain == 1.0:
            assert bound.max() < 1e-3
