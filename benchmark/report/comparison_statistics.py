"""The statistics of one comparison (:mod:`benchmark.report.comparisons`): one agent's
per-seed samples, the probability of improvement, the two-level bootstrap, the
permutation test, the interquartile mean and the percentile interval.

Every function takes its generator: the comparison seeds it by its names alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

LEVEL = 0.95
ALPHA = 0.05
BOOTSTRAP_RESAMPLES = 2000
PERMUTATION_RESAMPLES = 9999
ZERO_DIFFERENCE_RTOL = 1e-12
"""A difference of means this small relative to the means is float rounding, not a
difference (:func:`mean_difference`)."""


@dataclass(frozen=True)
class Samples:
    """One agent's data for one metric under one condition.

    Attributes:
        seeds: the seeds with a value, shape ``(n,)``.
        values: the per-seed figure, shape ``(n,)``; ``inf`` (or ``-inf`` for a metric
            where higher is better) for a censored value (steps-to-safe never reached).
        episodes: per seed, the episode values whose mean is that seed's figure, by
            episode id; None for a metric that is not a mean over episodes.
        episode_ids: per seed, the ids of ``episodes``' entries (same order).
    """

    seeds: np.ndarray
    values: np.ndarray
    episodes: tuple[np.ndarray, ...] | None = None
    episode_ids: tuple[np.ndarray, ...] | None = None

    def subset(self, seeds: np.ndarray) -> Samples:
        """These samples on ``seeds`` (each one of :attr:`seeds`), in that order."""
        where = [int(np.flatnonzero(self.seeds == s)[0]) for s in seeds]
        return Samples(
            seeds=self.seeds[where],
            values=self.values[where],
            episodes=None if self.episodes is None else tuple(self.episodes[i] for i in where),
            episode_ids=(
                None if self.episode_ids is None else tuple(self.episode_ids[i] for i in where)
            ),
        )


def improvement(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """P(X > Y) over all pairs of the last axes' entries, ties one half: ``x`` of shape
    ``(..., n)`` and ``y`` of shape ``(..., m)`` give shape ``(...)``."""
    gt = (x[..., :, None] > y[..., None, :]).mean(axis=(-2, -1))
    eq = (x[..., :, None] == y[..., None, :]).mean(axis=(-2, -1))
    return gt + 0.5 * eq


def oriented(values: np.ndarray, better: str) -> np.ndarray:
    """Values turned so that larger is better."""
    return -values if better == "lower" else values


def _compress(a: np.ndarray, b: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """The distinct rows of ``a`` (beside ``b``: pairs) and their shares: resampling
    ``len(a)`` rows with replacement is a multinomial draw over them."""
    rows = a[:, None] if b is None else np.column_stack([a, b])
    unique, counts = np.unique(rows, axis=0, return_counts=True)
    return unique, counts / len(rows)


def _episode_means(
    draws: np.ndarray,
    a: Samples,
    b: Samples | None,
    rng: np.random.Generator,
) -> np.ndarray:
    """Per drawn seed (``draws``: indices into the seeds, any shape), the mean of its
    episodes resampled with replacement; shape ``draws.shape + (1 or 2,)``: ``a``'s
    (and ``b``'s, from the same episodes, where ``b`` is given) resampled means."""
    out = np.full((*draws.shape, 1 if b is None else 2), np.nan)
    for i in range(len(a.seeds)):
        at = draws == i
        count = int(at.sum())
        if not count:
            continue
        ea = a.episodes[i]
        eb = None if b is None else b.episodes[i]
        rows, shares = _compress(ea, eb)
        counts = rng.multinomial(len(ea), shares, size=count)
        out[at] = counts @ rows / len(ea)
    return out


def _same_episodes(a: Samples, b: Samples) -> bool:
    return all(
        len(x) == len(y) and np.array_equal(x, y)
        for x, y in zip(a.episode_ids, b.episode_ids, strict=True)
    )


def bootstrap(
    a: Samples, b: Samples, paired: bool, rng: np.random.Generator, resamples: int
) -> tuple[np.ndarray, np.ndarray]:
    """Two-level bootstrap resamples of both agents' per-seed values: seeds drawn with
    replacement (the same draws for both where ``paired``), then, where the metric is a
    mean over episodes, each drawn seed's episodes (the same episodes for both where
    paired and the seed's episode ids match). Returns ``(A, B)`` of shapes
    ``(resamples, n_A)`` and ``(resamples, n_B)``."""
    episodic = a.episodes is not None and b.episodes is not None
    if paired:
        draws = rng.integers(len(a.seeds), size=(resamples, len(a.seeds)))
        if not episodic:
            return a.values[draws], b.values[draws]
        if _same_episodes(a, b):
            both = _episode_means(draws, a, b, rng)
            return both[..., 0], both[..., 1]
        return _episode_means(draws, a, None, rng)[..., 0], _episode_means(draws, b, None, rng)[
            ..., 0
        ]
    out = []
    for s in (a, b):
        draws = rng.integers(len(s.seeds), size=(resamples, len(s.seeds)))
        out.append(s.values[draws] if not episodic else _episode_means(draws, s, None, rng)[..., 0])
    return out[0], out[1]


def mean_difference(a: np.ndarray, b: np.ndarray) -> float:
    """``mean(a) − mean(b)`` from exactly rounded sums (``math.fsum``): the same values in
    any order give exactly 0. A difference within :data:`ZERO_DIFFERENCE_RTOL` of the
    means' size is rounding (of rates such as ``k/N`` summed in another grouping) and
    counts as 0."""
    mean_a, mean_b = math.fsum(a.tolist()) / len(a), math.fsum(b.tolist()) / len(b)
    difference = mean_a - mean_b
    if abs(difference) <= ZERO_DIFFERENCE_RTOL * max(abs(mean_a), abs(mean_b)):
        return 0.0
    return difference


def difference_sign(d: np.ndarray) -> np.ndarray:
    """−1, 0 or 1 per entry of a difference, with ``inf − inf`` a tie."""
    return np.where(np.isnan(d), 0.0, np.sign(d))


def permutation_p_value(
    a: np.ndarray, b: np.ndarray, paired: bool, censored: bool, rng: np.random.Generator
) -> float:
    """The two-sided permutation test's p-value for ``a`` against ``b``
    (``scipy.stats.permutation_test``): exact where the permutations number at most
    :data:`PERMUTATION_RESAMPLES`, else that many random ones. Paired: sign flips of
    the differences ``a − b`` (of their signs where ``censored``), statistic their mean;
    unpaired: relabellings of the pooled values, statistic the difference of means (the
    probability of improvement where ``censored``; ``a``, ``b`` oriented so that larger
    is better)."""
    if paired:
        with np.errstate(invalid="ignore"):
            d = difference_sign(a - b) if censored else a - b
        if not np.any(d):
            return 1.0
        data, kind = (d,), "samples"

        def statistic(x: np.ndarray, axis: int) -> np.ndarray:
            return np.mean(x, axis=axis)

    else:
        if np.array_equal(np.sort(a), np.sort(b)):
            return 1.0
        data, kind = (a, b), "independent"
        if censored:

            def statistic(x: np.ndarray, y: np.ndarray, axis: int) -> np.ndarray:
                return improvement(np.moveaxis(x, axis, -1), np.moveaxis(y, axis, -1))

        else:

            def statistic(x: np.ndarray, y: np.ndarray, axis: int) -> np.ndarray:
                return np.mean(x, axis=axis) - np.mean(y, axis=axis)

    result = stats.permutation_test(
        data,
        statistic,
        permutation_type=kind,
        vectorized=True,
        n_resamples=PERMUTATION_RESAMPLES,
        alternative="two-sided",
        rng=rng,
    )
    return float(result.pvalue)


def percentile_interval(values: np.ndarray) -> tuple[float, float]:
    low, high = np.percentile(values, [50 * (1 - LEVEL), 50 * (1 + LEVEL)])
    return float(low), float(high)


def iqm(values: np.ndarray) -> float:
    """The interquartile mean (``rliable``), from 4 finite seeds on; else NaN."""
    if len(values) < 4 or not np.all(np.isfinite(values)):
        return math.nan
    from rliable.metrics import aggregate_iqm

    return float(aggregate_iqm(values[:, None]))


def point_improvement(a: np.ndarray, b: np.ndarray) -> float:
    """P(A better) on the observed seeds (oriented values): ``rliable``'s where finite."""
    if np.all(np.isfinite(a)) and np.all(np.isfinite(b)):
        from rliable.metrics import probability_of_improvement

        return float(probability_of_improvement(a[:, None], b[:, None]))
    return float(improvement(a, b))


def benjamini_hochberg(p_values: np.ndarray) -> np.ndarray:
    """The Benjamini–Hochberg adjusted p-values of a family of tests, ``(m,)`` like
    ``p_values``: ``min over j ≥ i of m·p_(j)/j`` for the ``i``-th smallest (at most 1:
    ``j = m`` is the largest p itself). A test whose adjusted value is below α is a
    discovery at a false discovery rate of α over the family. NaN entries (tests not
    made) stay NaN and do not count in ``m``."""
    p = np.asarray(p_values, dtype=float)
    adjusted = np.full(p.shape, np.nan)
    made = np.flatnonzero(~np.isnan(p))
    if not len(made):
        return adjusted
    order = made[np.argsort(p[made], kind="stable")]
    m = len(order)
    scaled = p[order] * m / np.arange(1, m + 1)
    adjusted[order] = np.minimum.accumulate(scaled[::-1])[::-1]
    return adjusted
