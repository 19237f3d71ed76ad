"""The statistics the paper's tables report: Mann-Whitney U with its effect size, summaries over trials, and
the normalized score (x − random) / (reference − random)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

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


def bootstrap_normalized(value: Sequence[float], reference: Sequence[float], random: Sequence[float],
                         resamples: int = 2000, seed: int = 0) -> tuple[float, float] | None:
    """A 95 % percentile-bootstrap interval of ``over_random`` over trials, paired: trial i of each of the three
    ran from the same seed, so a resample draws the same trial indices for all three. None with fewer than two
    trials, or when the three do not have the same trials. The generator has a fixed seed, so a page or a table
    shows the same interval every time."""
    x, s, r = (np.asarray(a, dtype=float) for a in (value, reference, random))
    if not len(x) == len(s) == len(r) or len(x) < 2:
        return None
    picks = np.random.default_rng(seed).integers(0, len(x), size=(resamples, len(x)))
    top, bottom = x[picks].mean(1) - r[picks].mean(1), s[picks].mean(1) - r[picks].mean(1)
    kept = bottom != 0
    if not kept.any():
        return None
    ratios = top[kept] / bottom[kept]
    tail = (1 - INTERVAL) / 2 * 100
    low, high = np.percentile(ratios, [tail, 100 - tail])
    return float(low), float(high)
