"""The statistics the paper's tables report: Mann-Whitney U with its effect size, summaries over trials, and
the normalized score (x − random) / (reference − random)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence

import numpy as np

from lifelong.experiments.keys import CompoundKey

ALPHA = 0.05


def one_sided_mwu(lower: Sequence[float], higher: Sequence[float]) -> dict:
    """Mann-Whitney U with H1: ``lower`` < ``higher`` (so H0: ``lower`` >= ``higher``), plus the effect size
    A = P(higher > lower) + P(tie)/2 (Vargha-Delaney; 0.5 is no effect)."""
    from scipy.stats import mannwhitneyu  # scipy.stats takes a second to import: only here

    result = mannwhitneyu(higher, lower, alternative="greater")
    a = float(result.statistic) / (len(lower) * len(higher))
    return {"u": float(result.statistic), "p_value": float(result.pvalue), "reject_h0": bool(result.pvalue < ALPHA),
            "effect_a": a}


def summary(per_trial: np.ndarray) -> dict:
    """Mean and std over trials of each trial's average reward per episode, and those per-trial rewards (raw,
    for whoever checks a table); the per-episode points averaged over trials (what the paper's tests compare)."""
    trial_means = per_trial.mean(axis=1)
    return {"mean": float(trial_means.mean()), "std": float(trial_means.std()),
            "points": per_trial.mean(axis=0).tolist(), "band": per_trial.std(axis=0).tolist(),
            "per_trial": trial_means.tolist()}


def over_random(value: float, reference: float, random: float) -> float | None:
    """(value - random) / (reference - random): a ratio that stays meaningful when rewards are negative."""
    return (value - random) / (reference - random) if reference != random else None


def over_scratch(tested: Mapping[CompoundKey, dict], task: str, value: float) -> float | None:
    """``value`` normalized against ``task``'s scratch and random groups among ``tested`` (their summaries)."""
    scratch, random = tested[CompoundKey(task, "scratch", "scratch")], tested[CompoundKey(task, "random", "random")]
    return over_random(value, scratch["mean"], random["mean"])


INTERVAL = 0.95
"""The confidence level of every interval the project reports."""


def bootstrap_interval(statistic: Callable[[np.ndarray], np.ndarray], trials: int, resamples: int = 2000,
                       seed: int = 0) -> tuple[float, float] | None:
    """A 95 % percentile-bootstrap interval over ``trials`` trials: ``statistic`` takes a (resamples, trials)
    array of trial indices drawn with replacement and gives the statistic of each resample (non-finite values
    are dropped). None with fewer than two trials or no finite value. The generator has a fixed seed, so a page
    or a table shows the same interval every time."""
    if trials < 2:
        return None
    picks = np.random.default_rng(seed).integers(0, trials, size=(resamples, trials))
    with np.errstate(divide="ignore", invalid="ignore"):
        values = np.asarray(statistic(picks), dtype=float)
    values = values[np.isfinite(values)]
    if not len(values):
        return None
    tail = (1 - INTERVAL) / 2 * 100
    low, high = np.percentile(values, [tail, 100 - tail])
    return float(low), float(high)


def bootstrap_normalized(value: Sequence[float], reference: Sequence[float], random: Sequence[float],
                         resamples: int = 2000, seed: int = 0) -> tuple[float, float] | None:
    """The interval of ``over_random`` over trials, paired: trial i of each of the three ran from the same seed,
    so a resample draws the same trial indices for all three. None when the three do not have the same trials."""
    x, s, r = (np.asarray(a, dtype=float) for a in (value, reference, random))
    if not len(x) == len(s) == len(r):
        return None
    return bootstrap_interval(lambda p: (x[p].mean(1) - r[p].mean(1)) / (s[p].mean(1) - r[p].mean(1)), len(x),
                              resamples, seed)


def bootstrap_ratio(numerator: Sequence[float], denominator: Sequence[float], resamples: int = 2000,
                    seed: int = 0) -> tuple[float, float] | None:
    """The interval of mean(numerator) / mean(denominator) over paired trials (a saving: scratch's steps over
    the library's, trial i of both from the same seed)."""
    a, b = np.asarray(numerator, dtype=float), np.asarray(denominator, dtype=float)
    if len(a) != len(b):
        return None
    return bootstrap_interval(lambda p: a[p].sum(1) / b[p].sum(1), len(a), resamples, seed)
