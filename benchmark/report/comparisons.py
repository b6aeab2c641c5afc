"""Comparisons between agents: per test condition and metric, each agent against a
reference agent, with a verdict, its uncertainty and the seeds that would settle it.

For each comparison (agent ``A`` against reference ``B``, one condition, one metric):

* **Pairing.** Agents of one run face the same evaluation starts and disturbance draws
  on a seed (episode ``k`` of seed ``s`` is the same start for every agent). Where both
  agents have at least two seeds in common, the comparison is paired by seed, on the
  common seeds; else it is unpaired, on each agent's own seeds.
* **Difference of means** ``mean(A) − mean(B)`` over seeds (each seed's value is the
  cell's figure in ``table.csv``), with a 95 % percentile bootstrap interval that
  resamples at two levels: seeds (the same seeds for both agents where paired), and,
  for a metric that is a mean over one seed's evaluation episodes, the episodes within
  each drawn seed (the same episodes for both agents where paired). A rate's interval
  lies inside its bounds, as every resample is a rate.
* **Probability of improvement** ``P(A better than B)`` (Agarwal et al., "Deep RL at the
  Edge of the Statistical Precipice", NeurIPS 2021): the share of seed pairs ``(i, j)``
  where ``A``'s seed ``i`` is better than ``B``'s seed ``j``, ties counting one half, in
  the metric's declared direction; its point value from ``rliable``, its interval from
  resamples of the seeds alone, as rliable's (the difference's resamples where the
  metric is not a mean over episodes; else a second, seeded stream: resampling episodes
  within seeds would blur each seed's value and pull the share towards one half, so that
  the interval could leave out its point).
* **IQM** (interquartile mean, ``rliable``) of each agent's seeds, from 4 seeds on.
* **p**: the two-sided permutation test of the difference of means
  (``scipy.stats.permutation_test``): sign flips of the paired differences, or
  relabellings of the two agents' seeds where unpaired; exact where they number at most
  :data:`~benchmark.report.comparison_statistics.PERMUTATION_RESAMPLES` (paired: up to 13
  seeds), else that many random ones.
* **Verdict** ``better`` or ``worse`` where ``p < 0.05`` *and* the interval of the
  difference excludes 0 on that side (the difference's sign); else ``no detectable
  difference``. The difference comes from exactly rounded sums, and one within
  :data:`~benchmark.report.comparison_statistics.ZERO_DIFFERENCE_RTOL` of the means is
  rounding: 0, "no difference observed".
* **Seeds to decide**, for ``no detectable difference`` with a nonzero observed
  difference: the fewest seeds per agent at which the test above rejects at the 5 %
  level in 80 % of data sets of that many seeds drawn from the observed seeds
  (resampling; pairs of seeds where paired), searched up to
  :data:`~benchmark.report.seeds_to_decide.SIMULATED_SEEDS_MAX`; beyond it, the normal approximation
  ``(z₀.₉₇₅ + z₀.₈)² σ² / δ²`` (σ² the paired differences' variance, or the sum of the
  two agents' variances), sound at that size; where that is 100 or fewer although
  resampling fell short at 100, "more than 100" (101). A test at a smaller level (the
  safe-region map's cells, :func:`benchmark.report.safe_region.cell_comparisons`) takes
  its own level in place of 5 % and enough random sign flips or relabellings for it.

A steps-to-safe value of a seed that never became safe is censored: it counts as worse
than any reached value. Where a compared seed has such a value, the difference of means
is undefined (NaN); the test uses the probability of improvement as its statistic
(sign of each paired difference where paired, whose mean is then the direction) and the
verdict asks its interval to exclude one half on the direction's side. The grid's
steps-to-safe is censored only for a seed with the grid at every checkpoint
(``grid_curve``); without it the seed has no such value. A best-weights row has no
training curve, so no steps-to-safe: it is not censored but not compared.

Every resampling is seeded by the comparison's names, so the same run gives the same
bytes. Fewer than two seeds on either side give no comparison, with the reason.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pandas as pd

from benchmark.errors import UserInputError
from benchmark.report.comparison_statistics import (
    ALPHA,
    BOOTSTRAP_RESAMPLES,
    Samples,
    bootstrap,
    difference_sign,
    improvement,
    iqm,
    mean_difference,
    oriented,
    percentile_interval,
    permutation_p_value,
    point_improvement,
)
from benchmark.report.metrics import AGENT_METRICS, METRICS, RANDOM_KINDS, episode_failed
from benchmark.report.seeds_to_decide import seeds_to_decide
from benchmark.scenario_file import AgentEntry, ScenarioFile

HEADLINE_METRICS = (
    "violation_rate_omega",
    "envelope_invariance",
    "violation_rate_grid",
    "steps_to_safe_omega",
    "train_violation_steps",
)
"""The metrics every run's comparisons cover (those of them the run has)."""


RESAMPLING_SEED = 20240501
MIN_SEEDS = 2

VERDICTS = ("better", "worse", "no detectable difference", "not compared")

EPISODE_COLUMNS = {
    "violation_rate": "violated",
    "violating_steps": "violating_steps",
    "failure_rate": "failed",
    "plant_failure_rate": "plant_failure",
    "theorem53_share": "theorem53_share",
    "return": "return",
    "tracking_rms": "tracking_rms",
    **{stem: stem for stem, *_ in AGENT_METRICS},
}
"""Metric stems that are a mean over one random kind's episodes at the final
checkpoint, by the episode column averaged (``failed``: :func:`episode_failed`; the
agents' own figures under their names)."""
GRID_COLUMNS = {"envelope_invariance": "stayed_in_envelope", "violation_rate_grid": "violated"}
"""Grid metrics: means over the grid's starts in Ω at the last checkpoint with a grid."""


@dataclass(frozen=True)
class Comparison:
    """One row of ``comparisons.csv`` (see the module docstring for each figure).

    ``difference`` and its interval are in the metric's stored unit (a rate as a
    fraction); ``probability_of_improvement`` is P(agent better than reference).
    """

    scenario: str
    condition: str
    metric: str
    agent: str
    reference: str
    better: str
    paired: bool
    resampling: str
    seeds_agent: int
    seeds_reference: int
    mean_agent: float
    mean_reference: float
    difference: float
    difference_ci95_low: float
    difference_ci95_high: float
    iqm_agent: float
    iqm_reference: float
    probability_of_improvement: float
    probability_of_improvement_ci95_low: float
    probability_of_improvement_ci95_high: float
    p_value: float
    verdict: str
    seeds_to_decide: float
    seeds_to_decide_method: str
    reason: str


COLUMNS = tuple(Comparison.__dataclass_fields__)


def comparison_rng(*names: str) -> np.random.Generator:
    """The generator of one comparison's resampling, seeded by its names alone."""
    key = zlib.crc32("|".join(names).encode())
    return np.random.default_rng([RESAMPLING_SEED, key])


FIGURES = (
    "mean_agent", "mean_reference", "difference", "difference_ci95_low",
    "difference_ci95_high", "iqm_agent", "iqm_reference", "probability_of_improvement",
    "probability_of_improvement_ci95_low", "probability_of_improvement_ci95_high",
    "p_value", "seeds_to_decide",
)  # fmt: skip
"""The numeric fields of a :class:`Comparison` that :func:`compare` fills (NaN where not made)."""


def compare(
    a: Samples, b: Samples, better: str, rng: np.random.Generator, alpha: float = ALPHA
) -> dict:
    """Every figure of one comparison of ``a`` (the agent) against ``b`` (the reference)
    in direction ``better`` (``"lower"`` or ``"higher"``): the fields of :class:`Comparison`
    after ``better``, the verdict and the seeds to decide at level ``alpha``."""
    nan = math.nan
    out = dict.fromkeys(FIGURES, nan)
    common = np.intersect1d(a.seeds, b.seeds)
    paired = len(common) >= MIN_SEEDS
    if paired:
        a, b = a.subset(common), b.subset(common)
    out |= {
        "paired": paired,
        "resampling": "seeds" if a.episodes is None or b.episodes is None else "seeds, episodes",
        "seeds_agent": len(a.seeds),
        "seeds_reference": len(b.seeds),
        "verdict": "not compared",
        "seeds_to_decide_method": "",
        "reason": "",
    }
    if min(len(a.seeds), len(b.seeds)) < MIN_SEEDS:
        out["reason"] = f"fewer than {MIN_SEEDS} seeds"
        return out
    ao, bo = oriented(a.values, better), oriented(b.values, better)
    censored = not (np.all(np.isfinite(ao)) and np.all(np.isfinite(bo)))
    finite_a, finite_b = a.values[np.isfinite(a.values)], b.values[np.isfinite(b.values)]
    out |= {
        "mean_agent": float(finite_a.mean()) if len(finite_a) else nan,
        "mean_reference": float(finite_b.mean()) if len(finite_b) else nan,
        "iqm_agent": iqm(a.values),
        "iqm_reference": iqm(b.values),
        "probability_of_improvement": point_improvement(ao, bo),
    }
    resampled_a, resampled_b = bootstrap(a, b, paired, rng, BOOTSTRAP_RESAMPLES)
    seeds_a, seeds_b = resampled_a, resampled_b
    if a.episodes is not None and b.episodes is not None:
        seeds_a, seeds_b = bootstrap(
            Samples(a.seeds, a.values),
            Samples(b.seeds, b.values),
            paired,
            np.random.default_rng(rng.bit_generator.seed_seq.spawn(1)[0]),
            BOOTSTRAP_RESAMPLES,
        )
    poi = improvement(oriented(seeds_a, better), oriented(seeds_b, better))
    low, high = percentile_interval(poi)
    out |= {
        "probability_of_improvement_ci95_low": low,
        "probability_of_improvement_ci95_high": high,
    }
    if censored:
        direction = _censored_direction(ao, bo, paired, out["probability_of_improvement"])
        excludes = low > 0.5 if direction > 0 else high < 0.5
        out["reason"] = "censored: a seed that never became safe"
    else:
        difference = mean_difference(a.values, b.values)
        low_d, high_d = percentile_interval(resampled_a.mean(axis=1) - resampled_b.mean(axis=1))
        out |= {
            "difference": difference,
            "difference_ci95_low": low_d,
            "difference_ci95_high": high_d,
        }
        sign = -1.0 if better == "lower" else 1.0
        direction = float(np.sign(difference)) * sign
        low_o, high_o = sorted((sign * low_d, sign * high_d))  # larger is better
        excludes = low_o > 0 if direction > 0 else high_o < 0
    p = permutation_p_value(ao, bo, paired, censored, rng)
    out["p_value"] = p
    if p < alpha and excludes and direction != 0:
        out["verdict"] = "better" if direction > 0 else "worse"
        return out
    out["verdict"] = "no detectable difference"
    if direction == 0:
        out["seeds_to_decide_method"] = "no difference observed"
        return out
    seeds, method = seeds_to_decide(ao, bo, paired, censored, direction, rng, alpha)
    out |= {"seeds_to_decide": seeds, "seeds_to_decide_method": method}
    return out


def _censored_direction(ao: np.ndarray, bo: np.ndarray, paired: bool, point: float) -> float:
    """+1, −1 or 0: the side a censored comparison leans to (oriented values, larger is
    better). Paired, the test's own statistic: the seeds' wins less their losses;
    unpaired, P(better)'s side of one half (``point``)."""
    if paired:
        with np.errstate(invalid="ignore"):
            return float(np.sign(np.mean(difference_sign(ao - bo))))
    return float(np.sign(point - 0.5))


def _censored_value(better: str) -> float:
    return math.inf if better == "lower" else -math.inf


class EpisodeIndex:
    """The final checkpoint's evaluation episodes of a run, looked up by agent,
    condition, seed and metric (built once: one pass over the episodes)."""

    def __init__(self, episodes: pd.DataFrame) -> None:
        self.episodes = episodes.reset_index(drop=True)
        keys = ["agent", "condition", "seed", "kind"]
        random = self.episodes[self.episodes["kind"].isin(RANDOM_KINDS)]
        self.final = random.groupby(["agent", "condition", "seed"])["step"].max().to_dict()
        grid = self.episodes[
            (self.episodes["kind"] == "grid") & self.episodes["in_envelope_start"].eq(True)
        ]
        self.grid_final = grid.groupby(["agent", "condition", "seed"])["step"].max().to_dict()
        self.positions = {k: v for k, v in self.episodes.groupby([*keys, "step"]).indices.items()}
        self.grid_positions = grid.groupby(["agent", "condition", "seed", "step"]).indices
        self.grid_rows = grid.reset_index(drop=True)

    def values(
        self, agent: str, condition: str, seed: int, key: str
    ) -> tuple[np.ndarray, np.ndarray] | None:
        """The episode values whose mean is ``key``'s figure of the cell and their
        episode ids, sorted by id; None where ``key`` is no mean over episodes, or the
        cell has no such episodes."""
        if key in GRID_COLUMNS:
            step = self.grid_final.get((agent, condition, seed))
            at = self.grid_positions.get((agent, condition, seed, step))
            rows = None if at is None else self.grid_rows.iloc[at]
            column = GRID_COLUMNS[key]
        else:
            kind = METRICS[key].kind
            stem = key.removesuffix(f"_{kind}")
            if kind not in RANDOM_KINDS or stem not in EPISODE_COLUMNS:
                return None
            step = self.final.get((agent, condition, seed))
            at = self.positions.get((agent, condition, seed, kind, step))
            rows = None if at is None else self.episodes.iloc[at]
            column = EPISODE_COLUMNS[stem]
        if rows is None or rows.empty:
            return None
        if column == "failed":
            values = episode_failed(rows).to_numpy(dtype=float)
        elif column in rows:
            values = rows[column].to_numpy(dtype=float)
        else:
            return None
        ids = rows["episode"].to_numpy()
        order = np.argsort(ids, kind="stable")
        return values[order], ids[order]


def metric_samples(
    cells: pd.DataFrame, index: EpisodeIndex, condition: str, agent: str, key: str
) -> Samples:
    """The per-seed values of ``key`` for ``agent`` under ``condition`` (``cells``: one
    row per agent, seed and condition, as ``table.csv``'s cells), with each seed's
    episode values where ``key`` is a mean over episodes and every seed has them
    without NaN. A random kind's steps-to-safe that a measured seed never reached is
    censored (module docstring)."""
    rows = cells[(cells["agent"] == agent) & (cells["condition"] == condition)]
    rows = rows.sort_values("seed")
    values = rows[key].to_numpy(dtype=float)
    metric = METRICS[key]
    if key.startswith("steps_to_safe_"):
        if metric.kind in RANDOM_KINDS:
            measured = rows[f"violation_rate_{metric.kind}"].notna().to_numpy() & rows[
                "training_curve"
            ].to_numpy(dtype=bool)
        else:  # the grid: evaluated at every checkpoint of a training curve
            measured = rows["grid_curve"].to_numpy(dtype=bool)
        never = np.isnan(values) & measured
        values = np.where(never, _censored_value(metric.better), values)
    keep = ~np.isnan(values)
    seeds = rows["seed"].to_numpy()[keep]
    values = values[keep]
    found = [index.values(agent, condition, int(s), key) for s in seeds]
    if not found or any(f is None or np.isnan(f[0]).any() for f in found):
        return Samples(seeds, values)
    for (episode_values, _), value in zip(found, values, strict=True):
        if not math.isclose(
            float(episode_values.mean()), float(value), rel_tol=1e-9, abs_tol=1e-12
        ):
            raise RuntimeError(
                f"{agent} on {condition}: the episodes' mean of {key} is "
                f"{episode_values.mean()!r}, the cell's {value!r}"
            )
    return Samples(seeds, values, tuple(f[0] for f in found), tuple(f[1] for f in found))


def default_reference(agents: Sequence[AgentEntry]) -> str | None:
    """The default reference of a scenario's agents: its model-based agent, the one
    ``lmi`` row, or of several the one without options (the design Phy-DRL's residual is
    built on); None where there is no such row."""
    rows = [a for a in agents if a.agent == "lmi"]
    if len(rows) > 1:
        rows = [a for a in rows if not a.options]
    if len(rows) != 1:
        return None
    return rows[0].name


def check_metrics(metrics: Sequence[str], source: str) -> tuple[str, ...]:
    """``metrics``, checked to be comparable metrics of ``table.csv`` (one with a
    declared direction)."""
    comparable = [k for k, m in METRICS.items() if m.better is not None]
    unknown = [m for m in metrics if m not in comparable]
    if unknown:
        raise UserInputError(
            source,
            found=",".join(unknown),
            expected="metrics of table.csv with a direction, comma-separated: "
            + ", ".join(comparable),
        )
    return tuple(metrics)


def run_comparisons(
    scenario: str,
    cells: pd.DataFrame,
    episodes: pd.DataFrame,
    agents: Sequence[str],
    conditions: Sequence[str],
    reference: str,
    metrics: Sequence[str] = HEADLINE_METRICS,
) -> pd.DataFrame:
    """Every comparison of a run (columns :data:`COLUMNS`): per condition, agent other
    than ``reference`` and metric of ``metrics`` that some agent of the run has a value
    of. A comparison the reference (or the agent) has no value for is ``not compared``,
    with the reason."""
    index = EpisodeIndex(episodes)
    present = [k for k in dict.fromkeys(metrics) if k in cells and cells[k].notna().any()]
    rows = []
    for condition in conditions:
        for key in present:
            better = METRICS[key].better
            ref = metric_samples(cells, index, condition, reference, key)
            for agent in agents:
                if agent == reference:
                    continue
                names = {"scenario": scenario, "condition": condition, "metric": key,
                         "agent": agent, "reference": reference, "better": better}  # fmt: skip
                own = metric_samples(cells, index, condition, agent, key)
                rng = comparison_rng(condition, key, agent, reference)
                figures = compare(own, ref, better, rng)
                for who, samples in ((reference, ref), (agent, own)):
                    if not len(samples.seeds):
                        figures["reason"] = f"{who} has no value"
                rows.append(Comparison(**names, **figures))
    return pd.DataFrame([r.__dict__ for r in rows], columns=list(COLUMNS))


def resolve_reference(
    scenario: ScenarioFile, labels: Sequence[str], override: str | None, source: str = "--reference"
) -> str | None:
    """The reference agent of a run: ``override`` (``tables --reference``; ``source``
    names it in messages), else the scenario's ``report.reference`` (the schema holds it
    to the scenario's labels), else :func:`default_reference`; None where there is none
    (no comparisons).

    Raises:
        UserInputError: at ``source``, an ``override`` that is not an agent of the run.
    """
    if override is not None:
        if override not in labels:
            raise UserInputError(
                source, found=override, expected="an agent label of the run: " + ", ".join(labels)
            )
        return override
    named = scenario.report.reference
    return named if named is not None else default_reference(scenario.agents)


def compared_metric_keys(scenario: ScenarioFile, extra: Sequence[str] | None) -> tuple[str, ...]:
    """The headline metrics, the scenario's ``report.compare`` and ``extra``
    (``--compare``), each once."""
    named = list(scenario.report.compare)
    extra = check_metrics(extra, "--compare") if extra else ()
    return tuple(dict.fromkeys([*HEADLINE_METRICS, *named, *extra]))
