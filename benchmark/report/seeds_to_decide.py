"""Seeds to decide: the fewest seeds per agent at which a comparison's permutation test
would detect the observed difference (:mod:`benchmark.report.comparisons`).

Data sets of ``k`` seeds are drawn from the observed seeds (pairs of seeds where
paired), :data:`POWER_DATASETS` of them per ``k``, and the test decided on each by
:data:`POWER_PERMUTATIONS` sign flips or relabellings; the first ``k`` of
:func:`_candidates` whose share of decisions in the observed direction reaches
:data:`POWER` is the answer. Beyond :data:`SIMULATED_SEEDS_MAX`, the normal
approximation ``(z₀.₉₇₅ + z₀.₈)² σ² / δ²``.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from scipy import stats

from benchmark.report.comparison_statistics import ALPHA, difference_sign, improvement

POWER = 0.8
POWER_DATASETS = 200
POWER_PERMUTATIONS = 500
SIMULATED_SEEDS_MAX = 100
FELL_SHORT = "resampling fell short at"
"""How the method of a count beyond the search begins where the normal approximation
falls inside it: the count is then "more than" the search's largest (its value less 1)."""
CHUNK_ELEMENTS = 1 << 24
"""Entries of the relabelled arrays held at once by the unpaired test's simulation."""


def permutations_for(alpha: float) -> int:
    """Sign flips or relabellings per simulated test at level ``alpha``:
    :data:`POWER_PERMUTATIONS`, or more where a test at ``alpha`` needs them (at least
    ``10 / alpha``, so that a random-permutation p-value can fall well below ``alpha``)."""
    return max(POWER_PERMUTATIONS, math.ceil(10 / alpha))


def _flips(n: int, count: int, rng: np.random.Generator) -> np.ndarray:
    """Sign flips of ``n`` paired differences, shape ``(k, n)``: all ``2**n`` where that
    is at most 8 times ``count``, else ``count`` random ones."""
    if 2**n <= 8 * count:
        return np.array(list(itertools.product((1.0, -1.0), repeat=n)))
    return rng.choice((1.0, -1.0), size=(count, n))


def _two_sided(null: np.ndarray, observed: np.ndarray, exact: bool) -> np.ndarray:
    """Two-sided p-values of ``observed`` (shape ``(d,)``) against null statistics
    (shape ``(d, k)``), as ``scipy.stats.permutation_test`` computes them."""
    tol = 1e-12 * np.maximum(1.0, np.abs(observed))[:, None]
    greater = (null >= observed[:, None] - tol).sum(axis=1)
    less = (null <= observed[:, None] + tol).sum(axis=1)
    k = null.shape[1]
    if exact:
        p_greater, p_less = greater / k, less / k
    else:
        p_greater, p_less = (greater + 1) / (k + 1), (less + 1) / (k + 1)
    return np.minimum(1.0, 2 * np.minimum(p_greater, p_less))


def _unpaired_p(a: np.ndarray, b: np.ndarray, perms: np.ndarray, censored: bool) -> np.ndarray:
    """The relabelling test's p-values of the data sets (rows of ``a``, ``b``) under the
    relabellings ``perms`` (shape ``(k, 2n)``), and the observed statistics (centred)."""
    n = a.shape[1]
    pooled = np.concatenate([a, b], axis=1)
    x, y = pooled[:, perms[:, :n]], pooled[:, perms[:, n:]]
    if censored:
        observed, null = improvement(a, b), improvement(x, y)
    else:
        observed, null = a.mean(axis=1) - b.mean(axis=1), x.mean(axis=2) - y.mean(axis=2)
    p = _two_sided(null, observed, exact=False)
    return np.stack([p, observed - 0.5 if censored else observed])


def _decisions(
    a: np.ndarray,
    b: np.ndarray,
    paired: bool,
    censored: bool,
    rng: np.random.Generator,
    alpha: float = ALPHA,
) -> np.ndarray:
    """The test's decision at level ``alpha`` on each of ``d`` simulated data sets (rows
    of ``a``, ``b``, oriented: larger is better): +1 where it rejects with ``a`` better,
    −1 with ``a`` worse, 0 where it does not reject; shape ``(d,)``."""
    count = permutations_for(alpha)
    if paired:
        with np.errstate(invalid="ignore"):
            d = difference_sign(a - b) if censored else a - b
        flips = _flips(d.shape[1], count, rng)
        observed = d.mean(axis=1)
        null = d @ flips.T / d.shape[1]
        p = _two_sided(null, observed, exact=len(flips) == 2 ** d.shape[1])
    else:
        n = a.shape[1]
        perms = np.argsort(rng.random((count, 2 * n)), axis=1)
        per_set = count * 2 * n * (n if censored else 1)
        chunk = max(1, CHUNK_ELEMENTS // per_set)
        p, observed = np.concatenate(
            [
                _unpaired_p(a[i : i + chunk], b[i : i + chunk], perms, censored)
                for i in range(0, len(a), chunk)
            ],
            axis=1,
        )
    return np.where(p < alpha, np.sign(observed), 0.0)


def _candidates(n: int) -> list[int]:
    """Seed counts tried for :func:`seeds_to_decide`, above ``n``."""
    steps = [*range(2, 13), 14, 16, 20, 25, 30, 40, 50, 60, 80, SIMULATED_SEEDS_MAX]
    return [k for k in steps if k > n]


def seeds_to_decide(
    a: np.ndarray,
    b: np.ndarray,
    paired: bool,
    censored: bool,
    direction: float,
    rng: np.random.Generator,
    alpha: float = ALPHA,
) -> tuple[float, str]:
    """The fewest seeds per agent at which the permutation test detects the observed
    difference (its sign: ``direction``) with power :data:`POWER` at level ``alpha``,
    and how it was estimated (module docstring). ``a``, ``b``: the observed per-seed
    values, oriented (larger is better), paired where ``paired``."""
    n = len(a)
    for k in _candidates(n):
        if censored and not paired and k > 30:
            break
        if paired:
            pick = rng.integers(n, size=(POWER_DATASETS, k))
            xa, xb = a[pick], b[pick]
        else:
            xa = a[rng.integers(len(a), size=(POWER_DATASETS, k))]
            xb = b[rng.integers(len(b), size=(POWER_DATASETS, k))]
        power = float(np.mean(_decisions(xa, xb, paired, censored, rng, alpha) == direction))
        if power >= POWER:
            return float(k), "resampling the observed seeds"
    limit = SIMULATED_SEEDS_MAX if not (censored and not paired) else 30
    if censored:
        return math.nan, f"not reached with {limit} seeds (resampling the observed seeds)"
    delta = float(np.mean(a) - np.mean(b))
    variance = (
        float(np.var(a - b, ddof=1)) if paired else float(np.var(a, ddof=1) + np.var(b, ddof=1))
    )
    if variance == 0 or delta == 0:
        return math.nan, f"not reached with {limit} seeds (resampling the observed seeds)"
    z = stats.norm.ppf(1 - alpha / 2) + stats.norm.ppf(POWER)
    k = math.ceil(z**2 * variance / delta**2)
    if k <= limit:
        return float(limit + 1), (f"{FELL_SHORT} {limit} seeds; the normal approximation gives {k}")
    return float(k), "normal approximation"
