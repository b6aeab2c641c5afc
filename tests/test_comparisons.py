"""The comparisons between agents (benchmark.report.comparisons), against values worked
out by hand in the tests, by a second implementation (rliable, a brute-force
enumeration), and by simulation of a known distribution."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from rliable.metrics import probability_of_improvement

from benchmark.cli import main
from benchmark.report import comparison_tables, notes, plots, tables
from benchmark.report import seeds_to_decide as power
from benchmark.report.comparison_statistics import (
    Samples,
    benjamini_hochberg,
    bootstrap,
    improvement,
    iqm,
    percentile_interval,
    permutation_p_value,
    point_improvement,
)
from benchmark.report.comparisons import compare, comparison_rng, default_reference
from benchmark.report.manifest import ResolvedBudget, RunManifest
from benchmark.report.seeds_to_decide import seeds_to_decide
from benchmark.run_store import RunStore
from benchmark.scenario_file import AgentEntry, ScenarioFile
from tests.test_table_paper import toy_design
from tests.toy_problem import manifest_scenario

NAN = math.nan


def samples(values, seeds=None, episodes=None) -> Samples:
    values = np.asarray(values, dtype=float)
    seeds = np.arange(len(values)) if seeds is None else np.asarray(seeds)
    if episodes is None:
        return Samples(seeds, values)
    episodes = tuple(np.asarray(e, dtype=float) for e in episodes)
    ids = tuple(np.arange(len(e)) for e in episodes)
    return Samples(seeds, values, episodes, ids)


def rng() -> np.random.Generator:
    return np.random.default_rng(7)


# --- hand-computed oracles ------------------------------------------------------------


def test_every_a_above_every_b_is_improvement_one_and_better():
    # unpaired (no seed in common): 5 against 5, every A above every B; the exact test's
    # smallest two-sided p-value is 2 / C(10, 5) = 2 / 252
    a = samples([0.9, 0.8, 0.85, 0.95, 0.7], seeds=[0, 1, 2, 3, 4])
    b = samples([0.1, 0.2, 0.3, 0.15, 0.05], seeds=[10, 11, 12, 13, 14])
    out = compare(a, b, "higher", rng())
    assert out["paired"] is False
    assert out["probability_of_improvement"] == 1.0
    assert out["p_value"] == pytest.approx(2 / 252)
    assert out["verdict"] == "better"
    assert out["difference"] == pytest.approx(0.84 - 0.16)


def test_identical_samples_are_one_half_and_no_detectable_difference():
    a = samples([0.1, 0.4, 0.2, 0.3])
    out = compare(a, samples([0.1, 0.4, 0.2, 0.3]), "lower", rng())
    assert out["paired"] is True
    assert out["probability_of_improvement"] == 0.5
    assert out["p_value"] == 1.0
    assert out["difference"] == 0.0
    assert out["verdict"] == "no detectable difference"
    assert math.isnan(out["seeds_to_decide"])
    assert out["seeds_to_decide_method"] == "no difference observed"


def test_paired_sign_flip_p_value_enumerated_by_hand():
    # d = a - b = (1, 2, -0.5), mean 0.8333. The 2^3 flips' sums:
    # (+,+,+): 2.5  (+,+,-): 3.5  (+,-,+): -1.5  (+,-,-): -0.5
    # (-,+,+): 0.5  (-,+,-): 1.5  (-,-,+): -3.5  (-,-,-): -2.5
    # P(S >= 2.5) = 2/8, P(S <= 2.5) = 7/8: two-sided p = 2 * 2/8 = 0.5
    a, b = np.array([3.0, 4.0, 1.5]), np.array([2.0, 2.0, 2.0])
    assert permutation_p_value(a, b, paired=True, censored=False, rng=rng()) == 0.5
    # all three positive: the smallest p of three pairs, 2 * 1/8
    a = np.array([3.0, 4.0, 2.5])
    assert permutation_p_value(a, b, paired=True, censored=False, rng=rng()) == 0.25


def test_lower_is_better_gives_better_to_the_lower_agent():
    lower = samples([0.1, 0.0, 0.2, 0.1, 0.0, 0.1])
    higher = samples([0.5, 0.4, 0.6, 0.5, 0.3, 0.7])
    assert compare(lower, higher, "lower", rng())["verdict"] == "better"
    assert compare(higher, lower, "lower", rng())["verdict"] == "worse"
    # the same data where higher is better: the verdicts turn
    assert compare(lower, higher, "higher", rng())["verdict"] == "worse"
    out = compare(lower, higher, "lower", rng())
    # 6 pairs all favouring ``lower``: p = 2 / 2^6; P(better) counts all 36 seed pairs
    assert out["p_value"] == pytest.approx(2 / 64)
    hand = np.mean([[x < y for y in higher.values] for x in lower.values])
    assert out["probability_of_improvement"] == pytest.approx(hand)


def test_five_paired_seeds_cannot_decide_and_six_would():
    # 5 pairs all one way: the exact paired test's smallest p is 2/32 = 0.0625 > 0.05,
    # so the verdict waits; with 6 such pairs p = 2/64 < 0.05, the seeds to decide
    a, b = samples([1.0] * 5), samples([0.0] * 5)
    out = compare(a, b, "lower", rng())
    assert out["p_value"] == pytest.approx(0.0625)
    assert out["verdict"] == "no detectable difference"
    assert out["seeds_to_decide"] == 6.0
    assert out["seeds_to_decide_method"] == "resampling the observed seeds"


def test_fewer_than_two_seeds_is_never_a_verdict():
    out = compare(samples([0.1]), samples([0.9]), "lower", rng())
    assert out["verdict"] == "not compared" and out["reason"] == "fewer than 2 seeds"
    assert math.isnan(out["p_value"]) and math.isnan(out["difference"])


def test_censored_steps_to_safe_is_worse_than_any_reached_value():
    # the agent never becomes safe on 6 seeds (inf), the reference at step 0 on each
    never, at_zero = samples([math.inf] * 6), samples([0.0] * 6)
    out = compare(never, at_zero, "lower", rng())
    assert math.isnan(out["difference"])
    assert out["probability_of_improvement"] == 0.0
    assert out["verdict"] == "worse"
    # two censored seeds tie with each other
    tie = compare(samples([math.inf, 0.0]), samples([math.inf, 0.0]), "lower", rng())
    assert tie["probability_of_improvement"] == 0.5 and tie["p_value"] == 1.0


def test_paired_censored_direction_is_the_paired_signs():
    # 26 paired seeds: on 20 the agent is safe 1,000 steps before the reference (10k,
    # 20k, ... 200k), on 6 it never is (the reference at 5k). The sign test on 20 wins and
    # 6 losses: 2 · Σ_{k ≤ 6} C(26, k) / 2²⁶ = 2 · 313,912 / 2²⁶ = 0.0094 (9,999 random
    # flips here). All-pairs P(better) = 210/676 is below ½ (each reached value loses to
    # the reference's 5k seeds and its lower ones) with an interval below ½: the two
    # point different ways, so the verdict is undecided, never "worse"
    reached = np.arange(1, 21) * 10_000.0
    agent = samples(np.r_[reached - 1000, [math.inf] * 6])
    out = compare(agent, samples(np.r_[reached, [5000.0] * 6]), "lower", rng())
    assert out["p_value"] == pytest.approx(2 * 313_912 / 2**26, abs=0.003)
    assert out["probability_of_improvement"] == pytest.approx(210 / 676, rel=1e-12)
    assert out["probability_of_improvement_ci95_high"] < 0.5
    assert out["verdict"] == "no detectable difference"
    # 13 seeds (every flip enumerated), 11 wins and 2 losses: p = 2 · 92 / 2¹³; with the
    # agent safe at 1k, P(better) = 143/169 agrees with the signs: "better"
    early = samples(np.r_[[1000.0] * 11, [math.inf] * 2])
    reference = samples(np.r_[np.arange(1, 12) * 10_000.0, [5000.0] * 2])
    agreeing = compare(early, reference, "lower", rng())
    assert agreeing["p_value"] == pytest.approx(2 * 92 / 8192, rel=1e-12)
    assert agreeing["probability_of_improvement"] == pytest.approx(143 / 169, rel=1e-12)
    assert agreeing["verdict"] == "better"


def test_the_same_values_in_another_order_are_no_difference():
    # (0.1, 0.2, 0.3) against (0.3, 0.2, 0.1): the means are equal, though NumPy's
    # mean(a) − mean(b) is 5.6e-17; no difference is observed, so no seeds to decide
    a, b = samples([0.1, 0.2, 0.3]), samples([0.3, 0.2, 0.1])
    assert np.mean(a.values) - np.mean(b.values) != 0.0
    out = compare(a, b, "lower", rng())
    assert out["difference"] == 0.0
    assert out["verdict"] == "no detectable difference"
    assert out["seeds_to_decide_method"] == "no difference observed"
    assert math.isnan(out["seeds_to_decide"])


def test_grid_steps_to_safe_is_censored_where_the_grid_ran_at_every_checkpoint():
    from benchmark.report.comparisons import EpisodeIndex, metric_samples

    # the agent safe on the grid at 10k on seeds 0-5 and never on 6-9, the reference at
    # 20k on all ten: 6 paired wins and 4 losses, sign test 1 − C(10,5)/2¹⁰ = 772/1024
    n = 10
    cells = pd.DataFrame(
        {
            "agent": ["a"] * n + ["ref"] * n,
            "condition": "c",
            "seed": list(range(n)) * 2,
            "steps_to_safe_grid": [10_000.0] * 6 + [NAN] * 4 + [20_000.0] * n,
            "training_curve": True,
            "grid_curve": True,
        }
    )
    episodes = pd.DataFrame(
        {"agent": ["a"], "condition": "c", "seed": 0, "kind": "omega", "step": 1}
        | {"in_envelope_start": True, "episode": 0}
    )
    index = EpisodeIndex(episodes)
    agent = metric_samples(cells, index, "c", "a", "steps_to_safe_grid")
    reference = metric_samples(cells, index, "c", "ref", "steps_to_safe_grid")
    assert list(agent.values) == [10_000.0] * 6 + [math.inf] * 4
    out = compare(agent, reference, "lower", rng())
    assert out["p_value"] == pytest.approx(772 / 1024, rel=1e-12)
    assert out["verdict"] == "no detectable difference"
    # without the grid at every checkpoint a seed has no grid steps-to-safe: left out
    cells["grid_curve"] = [True] * 6 + [False] * 4 + [True] * n
    assert list(metric_samples(cells, index, "c", "a", "steps_to_safe_grid").seeds) == [
        0, 1, 2, 3, 4, 5,
    ]  # fmt: skip


def test_improvement_equals_rliable_and_brute_force():
    gen = np.random.default_rng(3)
    for _ in range(20):
        x = gen.integers(0, 4, size=gen.integers(2, 7)).astype(float)
        y = gen.integers(0, 4, size=gen.integers(2, 7)).astype(float)
        brute = np.mean([1.0 if u > v else 0.5 if u == v else 0.0 for u in x for v in y])
        assert improvement(x, y) == pytest.approx(brute)
        assert improvement(x, y) == pytest.approx(
            probability_of_improvement(x[:, None], y[:, None])
        )


def test_seeds_to_decide_beyond_simulation_is_the_normal_approximation():
    # a tiny mean difference in large noise: no simulated count up to 100 seeds reaches
    # 80 % power; (z_0.975 + z_0.8)^2 sigma^2 / delta^2 by hand
    d = np.array([1.0, -1.0, 1.1, -0.9, 1.0, -1.1])
    a, b = d, np.zeros_like(d)
    sigma2 = np.var(d, ddof=1)
    hand = math.ceil((1.959963984540054 + 0.8416212335729143) ** 2 * sigma2 / d.mean() ** 2)
    seeds, method = seeds_to_decide(a, b, True, False, 1.0, rng())
    assert method == "normal approximation"
    assert seeds == hand and seeds > 100


def test_seeds_to_decide_says_more_than_the_search_where_the_approximation_is_inside_it(
    monkeypatch,
):
    # wet_road's phydrl - lmi at -1.4 m/s, fall shares of 5 starts on 8 paired seeds
    # (lower is better): Δ = -0.05, var(d) = 0.22 / 7, so (z + z)^2 var / Δ^2 = 98.7 by hand.
    # Where resampling falls short at 100 seeds (here: no count is simulated), the answer
    # is "more than 100", not the approximation's 99 below the count that fell short.
    phydrl = np.array([0.8, 1.0, 0.6, 0.6, 0.6, 0.8, 0.8, 0.6])
    lmi = np.array([0.6, 0.8, 0.8, 0.8, 0.8, 1.0, 0.8, 0.6])
    monkeypatch.setattr(power, "_candidates", lambda n: [])
    seeds, method = seeds_to_decide(-phydrl, -lmi, True, False, 1.0, rng())
    hand = math.ceil((1.959963984540054 + 0.8416212335729143) ** 2 * (0.22 / 7) / 0.05**2)
    assert hand == 99
    assert seeds == 101 and method == (
        "resampling fell short at 100 seeds; the normal approximation gives 99"
    )


# --- the two-level bootstrap ----------------------------------------------------------


def test_episode_resampling_widens_the_interval_where_episodes_vary():
    # every seed's mean is 0.5 for both agents, from episodes that vary: resampling seeds
    # alone gives a zero-width interval, resampling episodes within seeds does not
    episodes = [[0, 1, 0, 1], [1, 0, 1, 0], [0, 0, 1, 1]]
    a = samples([0.5] * 3, episodes=episodes)
    b = samples([0.5] * 3, episodes=[[1, 0, 0, 1]] * 3)
    seeds_only_a, seeds_only_b = bootstrap(samples([0.5] * 3), samples([0.5] * 3), True, rng(), 500)
    assert np.ptp(seeds_only_a.mean(axis=1) - seeds_only_b.mean(axis=1)) == 0
    ra, rb = bootstrap(a, b, True, rng(), 500)
    assert np.ptp(ra.mean(axis=1) - rb.mean(axis=1)) > 0
    # every resample is a rate: inside [0, 1]
    assert ra.min() >= 0 and ra.max() <= 1


def test_the_improvement_interval_resamples_seeds_only_and_holds_its_point():
    """Every seed of A is above every seed of B (P = 1), by 2–6 points of a rate over 100
    episodes: resampling those episodes within seeds blurs each seed's value by about 5
    points and pulled the interval below its point (as on lane_wet_road: P = 0.99,
    interval [0.62, 0.92]). Over seeds alone, as rliable resamples, every resample keeps
    P = 1; and episodes that differ under the same seed means leave it unchanged."""
    draw = np.random.default_rng(3)

    def episodes(mean: float) -> np.ndarray:
        ones = round(mean * 100)
        return draw.permutation(np.r_[np.ones(ones), np.zeros(100 - ones)])

    a_means, b_means = [0.62, 0.63, 0.64, 0.65, 0.66, 0.62], [0.60] * 6
    a = samples(a_means, episodes=[episodes(m) for m in a_means])
    b = samples(b_means, episodes=[episodes(m) for m in b_means])
    out = compare(a, b, "higher", comparison_rng("improvement", "seeds"))
    assert out["probability_of_improvement"] == 1.0
    assert out["probability_of_improvement_ci95_low"] == 1.0
    assert out["probability_of_improvement_ci95_high"] == 1.0
    # the two-level resamples (still the difference's) would have left the point out
    ra, rb = bootstrap(a, b, True, rng(), 2000)
    assert percentile_interval(improvement(ra, rb))[1] < 1.0
    # the same seed means from other episodes: the same interval of P
    shuffled = samples(a_means, episodes=[draw.permutation(e) for e in a.episodes])
    again = compare(shuffled, b, "higher", comparison_rng("improvement", "seeds"))
    keys = ("probability_of_improvement_ci95_low", "probability_of_improvement_ci95_high")
    assert [again[k] for k in keys] == [out[k] for k in keys]


def test_paired_episode_resampling_keeps_shared_starts_together():
    # both agents fail on exactly the same episodes: resampled together, their seed
    # means stay equal in every resample
    episodes = [[0, 1, 1, 0, 0], [1, 1, 0, 0, 0]]
    values = [np.mean(e) for e in episodes]
    a, b = samples(values, episodes=episodes), samples(values, episodes=episodes)
    ra, rb = bootstrap(a, b, True, rng(), 300)
    assert np.array_equal(ra, rb)
    assert np.ptp(ra) > 0


def test_bootstrap_interval_covers_the_true_difference_about_95_percent():
    # seeds of two agents with a known mean difference 0.3 (normal seed figures):
    # the percentile interval covers it in about 95 % of 300 simulated experiments
    gen = np.random.default_rng(11)
    covered = 0
    trials = 300
    for t in range(trials):
        a = samples(gen.normal(1.3, 1.0, size=20))
        b = samples(gen.normal(1.0, 1.0, size=20), seeds=np.arange(100, 120))
        ra, rb = bootstrap(a, b, False, np.random.default_rng(t), 1000)
        low, high = np.percentile(ra.mean(axis=1) - rb.mean(axis=1), [2.5, 97.5])
        covered += low <= 0.3 <= high
    assert 0.89 <= covered / trials <= 0.99


# --- the reference and the run's tables -----------------------------------------------


def entries(*agents: dict) -> list[AgentEntry]:
    """A scenario's ``agents`` entries."""
    return [AgentEntry(**agent) for agent in agents]


def test_default_reference_is_the_lmi_row_phydrl_is_built_on():
    authors = [
        {"agent": "phydrl", "label": "phydrl_mlp", "options": {"network": "mlp"}},
        {"agent": "lmi", "label": "lmi_Fs", "options": {"residual_gain": False}},
        {"agent": "lmi", "label": "lmi_1.2Fs"},
    ]
    assert default_reference(entries(*authors)) == "lmi_1.2Fs"
    assert default_reference(entries({"agent": "drl"}, {"agent": "lmi"})) == "lmi"
    assert default_reference(entries({"agent": "drl"}, {"agent": "phydrl"})) is None


def write_run(root: Path, outcomes: dict[str, list[list[int]]], name: str = "cmp", extra=None):
    """A finished run: ``outcomes[agent][seed]`` the Ω episodes' violations (1/0) at the
    last checkpoint (checkpoint 0: every episode violates); the grid starts the same."""
    store = RunStore(root)
    agents = list(outcomes)
    seeds = list(range(len(next(iter(outcomes.values())))))
    resolved = {
        "name": name,
        "description": f"Run {name}",
        "agents": [{"agent": a} for a in agents],
        "test": [{"name": "c"}],
        "evaluation": {"envelope_grid": {"states": ["x", "y"], "steps": 5,
                                         "every_checkpoint": False}},
        **(extra or {}),
    }  # fmt: skip
    budget = {"total_steps": 100, "eval_interval": 100, "eval_episodes": 1, "grid_size": 2}
    store.write_manifest(
        manifest_scenario(resolved, budget),
        seeds,
        root,
        {"safety_box": {"x": 1.0, "y": 1.0}, "agent_options": {}, "exploration": {}},
    )
    store.write_design(toy_design())
    for agent, per_seed in outcomes.items():
        for seed, episodes in enumerate(per_seed):
            rows = []
            for step in (0, 100):
                for kind in ("omega", "grid"):
                    for k, bad in enumerate(episodes):
                        unsafe = bool(bad) or step == 0
                        rows.append({
                            "kind": kind, "episode": k, "agent": agent, "seed": seed,
                            "condition": "c", "step": step, "violated": unsafe,
                            "violating_steps": int(unsafe), "worst_margin": 0.5,
                            "fell": False, "plant_failure": False, "theorem53_share": 1.0,
                            "return": -float(unsafe), "tracking_rms": 0.1,
                            "time_to_violation_s": NAN, "in_envelope_start": True,
                            "stayed_in_envelope": not unsafe, "start_x": 0.1 * k,
                            "start_y": 0.0, "outcome": "violated" if unsafe else
                            "stayed in envelope",
                        })  # fmt: skip
                # a grid start outside Ω, which no grid figure counts
                rows.append({**rows[-1], "episode": len(episodes), "in_envelope_start": False,
                             "violated": True, "stayed_in_envelope": False})  # fmt: skip
            key = f"{agent}__seed{seed}"
            meta = {"key": key, "agent": agent, "seed": seed, "wall_s": 1.0, "parameters": 10}
            store.write_cell(key, rows, [], meta, b"")
    return store


def no_plots(monkeypatch) -> None:
    monkeypatch.setattr(plots, "write_plots", lambda *args, **kwargs: None)


SIX_SAFE = [[0, 0, 0, 0]] * 6
SIX_UNSAFE = [[1, 1, 0, 1], [1, 1, 1, 1], [1, 0, 1, 1], [1, 1, 1, 1], [1, 1, 1, 0], [1, 1, 1, 1]]


def test_run_tables_carry_the_comparisons(tmp_path, monkeypatch):
    no_plots(monkeypatch)
    store = write_run(tmp_path / "run", {"lmi": SIX_SAFE, "bad": SIX_UNSAFE, "same": SIX_SAFE})
    tables.write_tables(store)
    frame = pd.read_csv(store.root / "comparisons.csv")
    row = frame[(frame["agent"] == "bad") & (frame["metric"] == "violation_rate_omega")].iloc[0]
    # the bad agent's seed rates by hand: 3/4, 1, 3/4, 1, 3/4, 1 -> mean 0.875
    assert row["reference"] == "lmi" and bool(row["paired"])
    assert row["resampling"] == "seeds, episodes"
    assert row["mean_agent"] == pytest.approx(0.875) and row["mean_reference"] == 0.0
    assert row["difference"] == pytest.approx(0.875)
    assert 0.0 < row["difference_ci95_low"] <= 0.875 <= row["difference_ci95_high"] <= 1.0
    assert row["p_value"] == pytest.approx(2 / 64) and row["verdict"] == "worse"
    same = frame[(frame["agent"] == "same") & (frame["metric"] == "envelope_invariance")]
    assert same.iloc[0]["verdict"] == "no detectable difference"
    grid = frame[(frame["agent"] == "bad") & (frame["metric"] == "envelope_invariance")].iloc[0]
    # the grid's Ω starts only, resampled within seeds: 1 - 0.875 stay
    assert grid["resampling"] == "seeds, episodes" and grid["verdict"] == "worse"
    assert grid["mean_agent"] == pytest.approx(0.125) and grid["mean_reference"] == 1.0
    # never safe on any seed (every checkpoint violates): censored, and worse
    never = frame[(frame["agent"] == "bad") & (frame["metric"] == "steps_to_safe_omega")].iloc[0]
    assert never["verdict"] == "worse" and never["probability_of_improvement"] == 0.0
    assert math.isnan(never["difference"]) and never["reason"].startswith("censored")
    md = (store.root / "table.md").read_text()
    assert "## Comparisons against `lmi`" in md
    assert "| c | bad | Ω viol. [%] | 6 paired | +88 [" in md
    assert "| 0.0312 | **worse** |" in md
    tex = (store.root / "table.tex").read_text()
    assert r"bad & $88 \pm 14^{\downarrow}$" in tex
    assert r"$^{\uparrow}$/$^{\downarrow}$: better/worse than lmi" in tex
    # the same data give the same bytes
    first = (store.root / "comparisons.csv").read_bytes()
    tables.write_tables(store)
    assert (store.root / "comparisons.csv").read_bytes() == first


def test_a_reference_from_the_command_line_and_metrics_to_compare(tmp_path, monkeypatch):
    no_plots(monkeypatch)
    store = write_run(tmp_path / "run", {"lmi": SIX_SAFE, "bad": SIX_UNSAFE})
    tables.write_tables(store, reference="bad", compare=["return_omega", "failure_rate_omega"])
    frame = pd.read_csv(store.root / "comparisons.csv")
    assert set(frame["agent"]) == {"lmi"} and set(frame["reference"]) == {"bad"}
    row = frame[frame["metric"] == "return_omega"].iloc[0]
    assert row["verdict"] == "better" and row["difference"] == pytest.approx(0.875)
    assert row["resampling"] == "seeds, episodes"
    # no episode fell or failed: the failure rate, an episode mean too, is 0 for both
    failed = frame[frame["metric"] == "failure_rate_omega"].iloc[0]
    assert failed["resampling"] == "seeds, episodes" and failed["difference"] == 0.0


def test_bad_reference_and_metric_exit_2_and_write_nothing(tmp_path, capsys):
    store = write_run(tmp_path / "run", {"lmi": SIX_SAFE, "bad": SIX_UNSAFE})
    root = str(store.root)
    assert main(["tables", root, "--reference", "nobody"]) == 2
    err = capsys.readouterr().err
    assert "--reference: found 'nobody', expected an agent label of the run: lmi, bad" in err
    assert main(["tables", root, "--compare", "wall_s"]) == 2
    err = capsys.readouterr().err
    assert "--compare: found 'wall_s', expected metrics of table.csv with a direction" in err
    assert "comma-separated: violation_rate_omega, violating_steps_omega, " in err
    assert not (store.root / "table.md").exists() and not (store.root / "comparisons.csv").exists()
    named = write_run(tmp_path / "named", {"lmi": SIX_SAFE}, extra={"report": {"reference": "x"}})
    assert main(["tables", str(named.root)]) == 2
    # the manifest's scenario is read through the scenario file's schema, which holds
    # report.reference to the agents' labels
    assert "named/manifest.json (scenario): field 'report': found {'reference': 'x'}, " in (
        capsys.readouterr().err
    )


def test_one_seed_gives_no_verdict_and_the_table_says_why(tmp_path, monkeypatch):
    no_plots(monkeypatch)
    store = write_run(tmp_path / "run", {"lmi": [[0, 0]], "bad": [[1, 1]]})
    tables.write_tables(store)
    frame = pd.read_csv(store.root / "comparisons.csv")
    assert set(frame["verdict"]) == {"not compared"}
    assert set(frame["reason"]) == {"fewer than 2 seeds"}
    md = (store.root / "table.md").read_text()
    assert "Not compared: Ω viol. [%] (fewer than 2 seeds)" in md
    section = md.split("## Comparisons against `lmi`\n\n")[1]
    assert (
        section == "\nNot compared: Ω viol. [%] (fewer than 2 seeds); grid inv. [%] (fewer "
        "than 2 seeds); grid unsafe [%] (fewer than 2 seeds); Ω safe at [k steps] (fewer "
        "than 2 seeds).\n"
    )


def test_undecided_comparisons_say_what_would_decide_them(tmp_path, monkeypatch):
    no_plots(monkeypatch)
    store = write_run(tmp_path / "run", {"lmi": SIX_SAFE[:5], "bad": SIX_UNSAFE[:5]})
    tables.write_tables(store)
    md = (store.root / "table.md").read_text()
    assert (
        "- c, bad vs lmi, Ω viol. [%]: no detectable difference with 5 paired seeds; about 6 "
        "seeds would detect the observed +85-point difference (resampling the observed seeds)."
    ) in md
    assert "With fewer than 6 paired seeds no exact paired test can reach 5%" in md


def test_summary_of_two_runs_of_one_scenario_labels_rows_by_run(tmp_path, monkeypatch):
    before = write_run(tmp_path / "before", {"lmi": SIX_SAFE, "bad": SIX_UNSAFE})
    after = write_run(tmp_path / "after", {"lmi": SIX_SAFE, "bad": SIX_SAFE})
    table, md, tex = tables.write_summary([before.root, after.root], tmp_path / "out")
    assert table["scenario"].tolist() == ["cmp (before)"] * 2 + ["cmp (after)"] * 2
    assert "| cmp (before) | c | bad | 6 |" in md
    compared = pd.read_csv(tmp_path / "out" / "summary_comparisons.csv")
    verdicts = compared[compared["metric"] == "violation_rate_omega"].set_index("scenario")
    assert verdicts.loc["cmp (before)", "verdict"] == "worse"
    assert verdicts.loc["cmp (after)", "verdict"] == "no detectable difference"
    assert main(["summary", str(before.root), str(before.root)]) == 2


@pytest.mark.parametrize(
    ("total", "interval", "text"),
    [
        (200, 500, "200 training steps, evaluated at steps 0 and 200"),
        (0, 100, "untrained (0 training steps), evaluated once"),
        (1200, 500, "1,200 training steps, evaluated at steps 0, 500, 1,000 and 1,200"),
        (1000, 250, "1,000 training steps, evaluated every 250 steps"),
    ],
)
def test_notes_state_the_checkpoints_as_run(total, interval, text):
    fields = {"name": "s", "description": "", "agents": [{"agent": "lmi"}], "test": [{"name": "c"}]}
    budget = {"total_steps": total, "eval_interval": interval, "eval_episodes": 3}
    manifest = RunManifest(
        scenario=ScenarioFile.model_validate(manifest_scenario(fields)),
        budget=ResolvedBudget(name="full", seeds=[0], **budget),
        seeds=(0,),
        safety_box={},
        exploration={},
        knowledge={},
    )
    assert notes.budget_text(manifest) == f"1 seed (0); {text} on 3 episodes per random start kind"


def test_the_markdown_cells_by_hand():
    row = pd.Series({
        "scenario": "s", "condition": "wet_-1.4", "metric": "violation_rate_omega",
        "agent": "phydrl", "reference": "lmi", "paired": True, "seeds_agent": 3,
        "seeds_reference": 3, "difference": -0.3333, "difference_ci95_low": -0.6,
        "difference_ci95_high": 0.05, "probability_of_improvement": 0.7222,
        "probability_of_improvement_ci95_low": 0.3, "probability_of_improvement_ci95_high": 1.0,
        "iqm_agent": NAN, "iqm_reference": NAN, "p_value": 0.5,
        "verdict": "no detectable difference", "seeds_to_decide": 9.0,
        "seeds_to_decide_method": "resampling the observed seeds",
    })  # fmt: skip
    assert comparison_tables.difference_text(row) == "−33 [−60, +5]"
    assert comparison_tables.improvement_text(row) == "0.72 [0.30, 1.00]"
    assert comparison_tables.undecided_sentence(row, several=False) == (
        "wet_-1.4, phydrl vs lmi, Ω viol. [%]: no detectable difference with 3 paired seeds; "
        "about 9 seeds would detect the observed −33-point difference (resampling the "
        "observed seeds)"
    )
    tiny = row.copy()  # below the table's digits: one significant figure, not "0"
    tiny["difference"] = -0.0004
    assert "observed −0.04-point difference" in comparison_tables.undecided_sentence(tiny, False)
    beyond = row.copy()
    beyond["seeds_to_decide"] = 101.0
    beyond["seeds_to_decide_method"] = (
        "resampling fell short at 100 seeds; the normal approximation gives 99"
    )
    assert comparison_tables.undecided_sentence(beyond, several=False).endswith(
        "; more than 100 seeds would detect the observed −33-point difference (resampling "
        "fell short at 100 seeds; the normal approximation gives 99)"
    )


def test_the_note_says_where_p_came_from_random_permutations():
    # paired: 2¹³ = 8,192 sign flips are all made, 2¹⁴ = 16,384 are not; unpaired 5 and
    # 5 seeds: C(10, 5) = 252 relabellings, 8 and 8: C(16, 8) = 12,870
    def row(paired: bool, n: int) -> pd.Series:
        return pd.Series({"paired": paired, "seeds_agent": n, "seeds_reference": n})

    assert not comparison_tables.sampled_permutations(row(True, 13))
    assert comparison_tables.sampled_permutations(row(True, 14))
    assert not comparison_tables.sampled_permutations(row(False, 5))
    assert comparison_tables.sampled_permutations(row(False, 8))
    assert "random permutations" in comparison_tables.method_note(["lmi"], True, False, True)
    assert "random" not in comparison_tables.method_note(["lmi"], True, False, False)


def test_exact_permutation_agrees_with_a_brute_force_enumeration():
    gen = np.random.default_rng(5)
    for _ in range(5):
        a, b = gen.normal(size=4), gen.normal(size=4) + 0.5
        pooled = np.concatenate([a, b])
        observed = a.mean() - b.mean()
        null = [
            pooled[list(c)].mean() - np.delete(pooled, list(c)).mean()
            for c in itertools.combinations(range(8), 4)
        ]
        greater = np.mean([t >= observed - 1e-12 for t in null])
        less = np.mean([t <= observed + 1e-12 for t in null])
        brute = min(1.0, 2 * min(greater, less))
        assert permutation_p_value(a, b, False, False, rng()) == pytest.approx(brute)


def test_the_figure_of_the_comparisons_is_written(tmp_path):
    store = write_run(tmp_path / "run", {"lmi": SIX_SAFE, "bad": SIX_UNSAFE})
    tables.write_tables(store)
    assert (store.plots / "comparisons.png").stat().st_size > 0
    pdf = (store.plots / "comparisons.pdf").read_bytes()
    tables.write_tables(store)
    assert (store.plots / "comparisons.pdf").read_bytes() == pdf


def test_the_figure_draws_an_interval_that_leaves_out_its_point(tmp_path):
    """A percentile interval can leave out its point value (it did on lane_wet_road, P =
    0.98 with [0.64, 0.96], while P's interval still resampled episodes); the figure
    draws the interval from its ends instead of failing on a negative error bar."""
    from benchmark.report import plots

    store = write_run(tmp_path / "run", {"lmi": SIX_SAFE, "bad": SIX_UNSAFE})
    store.plots.mkdir(parents=True, exist_ok=True)
    row = {
        "condition": "nominal",
        "agent": "bad",
        "reference": "lmi",
        "metric": "envelope_invariance",
        "verdict": "no detectable difference",
        "probability_of_improvement": 0.98,
        "probability_of_improvement_ci95_low": 0.64,
        "probability_of_improvement_ci95_high": 0.96,
    }
    plots._comparisons(store, pd.DataFrame([row]), ["lmi", "bad"], ["nominal"])
    assert (store.plots / "comparisons.png").stat().st_size > 0


def test_a_reference_without_a_finished_cell_under_a_condition_is_exit_2(tmp_path, capsys):
    store = write_run(tmp_path / "run", {"lmi": SIX_SAFE, "bad": SIX_UNSAFE, "other": SIX_SAFE})
    for seed in range(6):
        (store.cells / f"other__seed{seed}.json").unlink()
    assert main(["tables", str(store.root), "--reference", "other"]) == 2
    err = capsys.readouterr().err
    assert "--reference: found 'other, which has no finished cell under c'" in err
    assert "expected an agent that ran under c: lmi, bad" in err


# --- the power simulation behind "seeds to decide" -------------------------------------


def test_candidate_seed_counts_by_hand():
    assert power._candidates(5) == [6, 7, 8, 9, 10, 11, 12, 14, 16, 20, 25, 30, 40, 50,
                                          60, 80, 100]  # fmt: skip
    assert power._candidates(1)[:2] == [2, 3]
    assert power._candidates(100) == []


def test_two_sided_p_values_by_hand():
    null = np.array([[-2.0, -1.0, 0.0, 1.0, 2.0], [-2.0, -1.0, 0.0, 1.0, 2.0]])
    observed = np.array([1.0, -2.0])
    # exact: P(T >= 1) = 2/5, P(T <= 1) = 4/5 -> 0.8; P(T <= -2) = 1/5 -> 0.4
    assert power._two_sided(null, observed, exact=True) == pytest.approx([0.8, 0.4])
    # random permutations: (count + 1) / (k + 1): (2+1)/6 -> 1.0; (1+1)/6 -> 2/3
    assert power._two_sided(null, observed, exact=False) == pytest.approx([1.0, 2 / 3])


def test_sign_flips_all_of_them_or_random_ones():
    flips = power._flips(3, power.POWER_PERMUTATIONS, rng())
    assert sorted(map(tuple, flips)) == sorted(itertools.product((1.0, -1.0), repeat=3))
    many = power._flips(13, power.POWER_PERMUTATIONS, rng())  # 2^13 > 4,000: random ones
    assert many.shape == (power.POWER_PERMUTATIONS, 13)
    assert set(np.unique(many)) == {-1.0, 1.0}


def test_simulated_decisions_agree_with_the_exact_test():
    gen = np.random.default_rng(2)
    a = gen.normal(0.6, 1.0, size=(40, 7))
    b = gen.normal(0.0, 1.0, size=(40, 7))
    decisions = power._decisions(a, b, True, False, rng())
    exact = [
        np.sign((x - y).mean()) * (permutation_p_value(x, y, True, False, rng()) < 0.05)
        for x, y in zip(a, b, strict=True)
    ]
    assert decisions.tolist() == exact and 0 < np.abs(decisions).sum() < 40
    # censored (signs of the paired differences): 7 of 7 pairs one way reject, mixed not
    worse = np.full((2, 7), np.inf)
    reached = np.array([[0.0] * 7, [0.0, np.inf, 0.0, np.inf, 0.0, np.inf, 0.0]])
    assert power._decisions(-worse, -reached, True, True, rng()).tolist() == [-1.0, 0.0]


def test_simulated_unpaired_decisions_reject_separation_only():
    separated = power._decisions(
        np.array([[5.0, 6.0, 7.0, 8.0, 9.0, 10.0]]), np.array([[0.0, 1, 2, 3, 4, 4.5]]),
        False, False, rng(),
    )  # fmt: skip
    mixed = power._decisions(
        np.array([[0.0, 2, 4, 6, 8, 10]]), np.array([[1.0, 3, 5, 7, 9, 11]]), False, False, rng()
    )
    assert separated.tolist() == [1.0] and mixed.tolist() == [0.0]
    censored = power._decisions(
        np.array([[-np.inf] * 6]), np.array([[0.0] * 6]), False, True, rng()
    )
    assert censored.tolist() == [-1.0]


def test_seeds_to_decide_against_the_binomial_power_by_hand():
    # paired differences of +1 on 9 seeds and -1 on one: with N seeds the sign-flip test
    # rejects where the -1s number at most k*(N), the largest k with 2 P(Bin(N, ½) <= k)
    # < 0.05; its power is P(Bin(N, 0.1) <= k*(N)): 0.697 at 11 seeds, 0.889 at 12
    from scipy.stats import binom

    def power(n):
        k = max(k for k in range(-1, n) if k < 0 or 2 * binom.cdf(k, n, 0.5) < 0.05)
        return binom.cdf(k, n, 0.1)

    assert power(11) == pytest.approx(0.697, abs=1e-3)
    assert power(12) == pytest.approx(0.889, abs=1e-3)
    d = np.array([1.0] * 9 + [-1.0])
    seeds, method = seeds_to_decide(d, np.zeros(10), True, False, 1.0, rng())
    assert (seeds, method) == (12.0, "resampling the observed seeds")


def test_seeds_to_decide_unpaired_and_censored():
    # two seeds each, A above B: relabellings of 3 + 3 give p >= 2/20 = 0.1, never 5 %;
    # of 4 + 4, p = 2/70 = 0.029: 4 seeds
    seeds, _ = seeds_to_decide(np.array([1.0, 1.1]), np.array([0.0, 0.1]), False, False, 1.0,
                               rng())  # fmt: skip
    assert seeds == 4.0
    # censored and unpaired: A never safe on half its seeds, B always at 0. With N seeds
    # each the test on P(better) is Fisher's exact test of A's K never-safe seeds among
    # the pooled K: power(N) = sum_K Bin(K; N, ½) [2 P(hypergeom(2N, K, N) >= K) < 0.05],
    # 0.726 at 11 seeds, 0.806 at 12, 0.910 at 14: the simulation (200 data sets) finds
    # the crossing at 12 or, within its Monte Carlo error, at the next count tried
    from scipy.stats import binom, hypergeom

    def power(n):
        return sum(
            binom.pmf(k, n, 0.5) * (min(1, 2 * hypergeom.sf(k - 1, 2 * n, k, n)) < 0.05)
            for k in range(n + 1)
        )

    assert power(11) < 0.8 <= power(12)
    seeds, method = seeds_to_decide(
        np.array([-np.inf, 0.0]), np.array([0.0, 0.0]), False, True, -1.0, rng()
    )
    assert seeds in (12.0, 14.0) and method == "resampling the observed seeds"


def test_seeds_are_resampled_as_drawn():
    # seeds with all-0, all-0 and all-1 episodes: every resampled seed value is 0 or 1,
    # and a third of them are 1 (each seed drawn with probability 1/3)
    episodes = [[0.0] * 4, [0.0] * 4, [1.0] * 4]
    a = samples([0.0, 0.0, 1.0], episodes=episodes)
    ra, rb = bootstrap(a, a, True, rng(), 3000)
    assert set(np.unique(ra)) == {0.0, 1.0} and np.array_equal(ra, rb)
    assert ra.mean() == pytest.approx(1 / 3, abs=0.02)
    # a few resamples of six seeds leave seeds undrawn: still every value is a seed's
    six = samples([0.0] * 5 + [1.0], episodes=[[0.0] * 3] * 5 + [[1.0] * 3])
    for resamples in range(1, 6):
        out, _ = bootstrap(six, six, True, rng(), resamples)
        assert np.isfinite(out).all() and set(np.unique(out)) <= {0.0, 1.0}


def test_episodes_of_other_starts_are_resampled_apart():
    # the same episode values under other ids (other starts): resampled independently,
    # so the two agents' resamples differ; under the same ids they would be equal
    values = [[0.0, 1.0, 0.0, 1.0], [1.0, 1.0, 0.0, 0.0]]
    a = samples([0.5, 0.5], episodes=values)
    b = Samples(a.seeds, a.values, a.episodes, tuple(np.arange(10, 14) for _ in range(2)))
    ra, rb = bootstrap(a, b, True, rng(), 400)
    assert not np.array_equal(ra, rb)
    assert ra.mean() == pytest.approx(0.5, abs=0.05) and rb.mean() == pytest.approx(0.5, abs=0.05)


def test_unpaired_bootstrap_with_and_without_episodes():
    a = samples([0.25, 0.75], seeds=[0, 1], episodes=[[0, 0, 0, 1], [1, 1, 1, 0]])
    b = samples([0.5, 1.0], seeds=[5, 6], episodes=[[0, 1], [1, 1]])
    ra, rb = bootstrap(a, b, False, rng(), 2000)
    assert ra.shape == (2000, 2) and rb.shape == (2000, 2)
    # two-level: other values than the seeds' own appear (0, 0.5, 1 for a), means kept
    assert {0.0, 0.5, 1.0} <= set(np.unique(ra))
    assert ra.mean() == pytest.approx(0.5, abs=0.02) and rb.mean() == pytest.approx(0.75, abs=0.02)
    # one side without episodes: seeds alone for both, each value one of the seeds'
    sa, sb = bootstrap(a, samples([0.5, 1.0], seeds=[5, 6]), False, rng(), 200)
    assert set(np.unique(sa)) <= {0.25, 0.75} and set(np.unique(sb)) <= {0.5, 1.0}


def test_more_two_sided_and_flip_cases_by_hand():
    null = np.array([[-2.0, -1.0, 0.0, 1.0, 2.0]] * 2)
    # observed 2: P(T >= 2) = 1/5 -> exact 0.4, random (1+1)/6 -> 2/3; observed 0: both
    # tails 3/5 (exact) or 4/6: p capped at 1
    assert power._two_sided(null, np.array([2.0, 0.0]), True) == pytest.approx([0.4, 1.0])
    assert power._two_sided(null, np.array([2.0, 0.0]), False) == pytest.approx([2 / 3, 1.0])
    assert power._flips(11, power.POWER_PERMUTATIONS, rng()).shape == (
        2048,
        11,
    )  # 2^11 <= 4,000: all
    assert power._flips(12, power.POWER_PERMUTATIONS, rng()).shape == (power.POWER_PERMUTATIONS, 12)
    assert power._flips(8, power.POWER_PERMUTATIONS, rng()).shape == (256, 8)


def test_simulated_unpaired_decisions_per_data_set_and_direction():
    # two data sets in one call: a difference of 0.3 (each A above each B) and none
    a = np.array([[0.30, 0.31, 0.32, 0.33, 0.34, 0.35], [0.0, 2, 4, 6, 8, 10]])
    b = np.array([[0.00, 0.01, 0.02, 0.03, 0.04, 0.05], [1.0, 3, 5, 7, 9, 11]])
    assert power._decisions(a, b, False, False, rng()).tolist() == [1.0, 0.0]
    # censored: never safe against reached, one way and the other
    never, reached = np.full((1, 6), -np.inf), np.zeros((1, 6))
    assert power._decisions(reached, never, False, True, rng()).tolist() == [1.0]
    assert power._decisions(never, reached, False, True, rng()).tolist() == [-1.0]


def test_seeds_to_decide_censored_paired_beyond_thirty():
    # paired signs: +1 on 2 of 9 seeds, ties on the rest. N seeds reject where at least 6
    # are nonzero (2/2^6 < 0.05 <= 2/2^5): power P(Bin(N, 2/9) >= 6), 0.684 at 30 seeds
    # and 0.907 at 40, by hand
    from scipy.stats import binom

    assert 1 - binom.cdf(5, 30, 2 / 9) < 0.8 <= 1 - binom.cdf(5, 40, 2 / 9)
    a = np.array([-1.0, -1.0] + [-np.inf] * 7)
    b = np.array([-np.inf] * 9)
    seeds, method = seeds_to_decide(a, b, True, True, 1.0, rng())
    assert seeds in (40.0, 50.0) and method == "resampling the observed seeds"


def test_seeds_to_decide_normal_approximation_unpaired_and_ties():
    # unpaired, a mean difference of 0.1 in unit noise: (z + z)^2 (var a + var b) / 0.1^2
    a = np.array([1.1, -0.9, 1.2, -0.8, 1.0, -1.0, 0.9, -1.1])
    b = np.array([1.0, -1.0, 1.1, -0.9, 0.9, -1.1, 0.8, -1.2])
    hand = math.ceil(
        (1.959963984540054 + 0.8416212335729143) ** 2
        * (np.var(a, ddof=1) + np.var(b, ddof=1))
        / (a.mean() - b.mean()) ** 2
    )
    seeds, method = seeds_to_decide(a, b, False, False, 1.0, rng())
    assert (seeds, method) == (hand, "normal approximation")
    # paired, a shifted reference: delta is mean(a) - mean(b), not their sum
    d = np.array([1.0, -1.0, 1.1, -0.9, 1.0, -1.1])
    shifted, _ = seeds_to_decide(d + 0.5, np.full(6, 0.5), True, False, 1.0, rng())
    sigma2 = np.var(d, ddof=1)
    assert shifted == math.ceil(
        (1.959963984540054 + 0.8416212335729143) ** 2 * sigma2 / d.mean() ** 2
    )
    # differences below the tests' tolerance count as ties: nothing to detect
    tiny, method = seeds_to_decide(np.full(6, 1e-14), np.zeros(6), True, False, 1.0, rng())
    assert math.isnan(tiny) and method.startswith("not reached with 100 seeds")
    # censored and unpaired, too weak to decide within 30 seeds
    weak, method = seeds_to_decide(
        np.array([-np.inf] + [0.0] * 9), np.zeros(10), False, True, -1.0, rng()
    )
    assert math.isnan(weak)
    assert method == "not reached with 30 seeds (resampling the observed seeds)"


def test_permutation_p_values_censored_and_reproducible():
    # paired censored: ties (never safe on both) are no evidence either way
    assert permutation_p_value(np.full(6, np.inf), np.full(6, np.inf), True, True, rng()) == 1.0
    # the signs of a - b, not a + b: a below b on all six pairs is -1 six times
    a, b = np.array([-3.0, -2.0, -1.0, -4.0, -5.0, -6.0]), np.full(6, 1.0)
    assert permutation_p_value(a, b, True, True, rng()) == pytest.approx(2 / 64)
    # unpaired censored against a brute-force enumeration of the relabellings
    x, y = np.array([-np.inf, -np.inf, -np.inf, 0.0]), np.array([0.0, 0.0, 0.0, 0.0])
    pooled = np.concatenate([x, y])
    observed = improvement(x, y)
    null = [
        improvement(pooled[list(c)], np.delete(pooled, list(c)))
        for c in itertools.combinations(range(8), 4)
    ]
    brute = min(
        1.0,
        2 * min(np.mean([t >= observed - 1e-12 for t in null]),
                np.mean([t <= observed + 1e-12 for t in null])),
    )  # fmt: skip
    assert permutation_p_value(x, y, False, True, rng()) == pytest.approx(brute)
    # more relabellings than 9,999 (8 + 8: 12,870): random ones, the same for one seed
    gen = np.random.default_rng(4)
    u, v = gen.normal(size=8), gen.normal(size=8) + 0.4
    first = permutation_p_value(u, v, False, False, np.random.default_rng(9))
    assert permutation_p_value(u, v, False, False, np.random.default_rng(9)) == first
    assert permutation_p_value(u, v, False, False, np.random.default_rng(10)) != first


def test_interquartile_mean_and_percentiles_by_hand():
    assert iqm(np.array([1.0, 2.0, 3.0, 4.0])) == 2.5  # mean of 2 and 3
    assert iqm(np.array([10.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, -20.0])) == 3.5
    assert math.isnan(iqm(np.array([1.0, 2.0, 3.0])))
    assert math.isnan(iqm(np.array([1.0, 2.0, 3.0, np.inf])))
    assert percentile_interval(np.arange(1001.0)) == pytest.approx((25.0, 975.0))
    assert point_improvement(np.array([1.0, 2.0]), np.array([0.0, 2.0])) == 0.625
    censored = point_improvement(np.array([-np.inf, 2.0]), np.array([0.0, 2.0]))
    assert censored == pytest.approx(0.375)


def test_the_resampling_is_seeded_by_the_comparisons_names():
    first = comparison_rng("c", "violation_rate_omega", "phydrl", "lmi").random(4)
    again = comparison_rng("c", "violation_rate_omega", "phydrl", "lmi").random(4)
    other = comparison_rng("c", "violation_rate_omega", "drl", "lmi").random(4)
    assert np.array_equal(first, again) and not np.array_equal(first, other)


def test_benjamini_hochberg_against_the_step_up_by_hand() -> None:
    """p = (0.01, 0.04, 0.03, 0.005), m = 4: sorted 0.005, 0.01, 0.03, 0.04 scale to
    4·p/i = 0.02, 0.02, 0.04, 0.04, already monotone. (0.04, 0.041, 0.5): 0.12, 0.0615,
    0.5, whose running minimum from the top makes the first 0.0615. (0.6, 0.7): 1.2 and
    0.7, the running minimum keeps both at most 1. A NaN is no test."""
    assert benjamini_hochberg(np.array([0.01, 0.04, 0.03, 0.005])) == pytest.approx(
        [0.02, 0.04, 0.04, 0.02]
    )
    assert benjamini_hochberg(np.array([0.04, 0.041, 0.5])) == pytest.approx([0.0615, 0.0615, 0.5])
    adjusted = benjamini_hochberg(np.array([0.02, np.nan, 0.9]))
    assert adjusted[0] == pytest.approx(0.04) and math.isnan(adjusted[1]) and adjusted[2] == 0.9
    assert benjamini_hochberg(np.array([0.6, 0.7])) == pytest.approx([0.7, 0.7])


def test_simulated_decisions_at_a_smaller_level_and_in_chunks(monkeypatch):
    # 8 paired seeds all one way: exact p = 2/256 = 0.0078, rejected at 5 % and not at
    # 5 %/36 = 0.0014; 12 seeds (2/4096 = 0.00049, all 4,096 flips since 4,096 <= 8 ·
    # 7,200) are rejected at both
    assert power.permutations_for(0.05) == power.POWER_PERMUTATIONS
    assert power.permutations_for(0.05 / 36) == 7200
    eight, twelve = np.ones((1, 8)), np.ones((1, 12))
    assert power._decisions(eight, 0 * eight, True, False, rng()).tolist() == [1.0]
    assert power._decisions(eight, 0 * eight, True, False, rng(), 0.05 / 36).tolist() == [0.0]
    assert power._decisions(twelve, 0 * twelve, True, False, rng(), 0.05 / 36).tolist() == [1.0]
    # the unpaired simulation held in chunks of data sets decides as in one piece
    gen = np.random.default_rng(5)
    a, b = gen.normal(0.8, 1.0, size=(30, 6)), gen.normal(0.0, 1.0, size=(30, 6))
    whole = power._decisions(a, b, False, False, rng())
    monkeypatch.setattr(power, "CHUNK_ELEMENTS", 7 * power.POWER_PERMUTATIONS * 12)
    assert power._decisions(a, b, False, False, rng()).tolist() == whole.tolist()
    assert 0 < np.abs(whole).sum() < 30
