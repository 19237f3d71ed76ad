"""Whether a compound's arena lets its constituents all be done at once: a compound whose skill cannot earn a
constituent's reward there measures nothing about it, and any start meets its target (the Burger's B5-min to
B7-min, whose light was out of reach, were such compounds).

The check runs, in the compound's test arena and on solve's check seeds, the random policy, the compound's
full-budget scratch skills and each constituent's own full-budget skills, scoring every run on every
constituent's reward. A constituent is *done* by the compound's skill when that skill's reward on it is well
above the floor (the random policy's mean on the same starts): above it for the trials' skills (a one-sided
sign test over trials, each an independently trained skill scored by its mean over the starts, so that five of
five, or nine of ten, must be above), and by at least :data:`SHARE` of the way from the floor to the
constituent's own skill.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass

from lifelong.experiments.stats import ALPHA
from lifelong.measure.trials import RANDOM, score_trials
from lifelong.tasks import TaskSpec

SHARE = 0.25
"""How far from the floor to the constituent's own skill the compound's skill must get on its reward."""


@dataclass(frozen=True)
class ConstituentCheck:
    """One constituent's rewards per check episode in the compound's arena."""

    task: str
    floor: float
    """The random policy's mean."""
    own: float
    """The constituent's own full-budget skills' mean (over trials)."""
    compound: float
    """The compound's full-budget scratch skills' mean (over trials)."""
    share: float | None
    """(compound − floor) / (own − floor); None where the own skill does no better than the floor."""
    p_value: float | None
    """One-sided sign test, the compound's trials above the floor; None where too few trials differ from it
    ever to reach significance."""

    @property
    def done(self) -> bool:
        return self.compound > self.floor and not self._unsure and (self.share is None or self.share >= SHARE)

    @property
    def _unsure(self) -> bool:
        return self.p_value is not None and self.p_value >= ALPHA

    @property
    def why(self) -> str:
        """What fails, or "" when the constituent is done."""
        if self.done:
            return ""
        if self.compound <= self.floor:
            return (f"{self.task}: the compound's scratch skill earns {self.compound:.1f}, not above the random "
                    f"policy's {self.floor:.1f}" + ("" if self.own > self.floor else
                                                     f" (nor does {self.task}'s own skill: {self.own:.1f})"))
        if self._unsure:
            return (f"{self.task}: the compound's scratch skill earns {self.compound:.1f}, not significantly above "
                    f"the random policy's {self.floor:.1f} (p = {self.p_value:.2f})")
        return (f"{self.task}: the compound's scratch skill earns {self.compound:.1f}, {self.share:.0%} of the way "
                f"from the random policy's {self.floor:.1f} to {self.task}'s own skill's {self.own:.1f} "
                f"(at least {SHARE:.0%} counts)")


@dataclass(frozen=True)
class Doability:
    """Whether one compound's constituents can all be done at once in its arena."""

    compound: str
    arena: str
    constituents: tuple[ConstituentCheck, ...]

    @property
    def ok(self) -> bool:
        return all(c.done for c in self.constituents)

    @property
    def why(self) -> str:
        return "; ".join(c.why for c in self.constituents if not c.done)

    def to_dict(self) -> dict:
        return {"ok": self.ok, "why": self.why, "arena": self.arena,
                "constituents": [asdict(c) for c in self.constituents]}


def check_doable(spec: TaskSpec, constituents: Sequence[TaskSpec], compound_skills: Sequence[int],
                 own_skills: Mapping[str, Sequence[int]], policy, seeds: Sequence[int], episodes: int, steps: int,
                 deterministic: bool = True) -> Doability:
    """The check of the module docstring for the compound ``spec``. ``policy`` loads a stored skill's policy
    (:meth:`~lifelong.rooms.store.Store.policy`)."""
    from scipy.stats import binomtest  # a second to import: only here

    arena = spec.resolve_arena(None)
    groups: list[tuple[str, list]] = [("random", [RANDOM]), ("compound", [policy(k) for k in compound_skills])]
    groups += [(c.name, [policy(k) for k in own_skills[c.name]]) for c in constituents]
    policies = [p for _, ps in groups for p in ps for _ in seeds]
    starts = [s for _, ps in groups for _ in ps for s in seeds]
    scores = score_trials(policies, [c.reward_function() for c in constituents], arena, episodes, steps, starts,
                          deterministic).mean(axis=2)  # (constituents, runs): reward per episode
    by_group, at = {}, 0
    for name, ps in groups:
        n = len(ps) * len(seeds)
        by_group[name] = scores[:, at:at + n].reshape(len(constituents), len(ps), len(seeds))
        at += n
    checks = []
    for i, c in enumerate(constituents):
        floor_runs, compound_runs = by_group["random"][i][0], by_group["compound"][i]  # (seeds,), (skills, seeds)
        floor, own, mine = float(floor_runs.mean()), float(by_group[c.name][i].mean()), float(compound_runs.mean())
        share = (mine - floor) / (own - floor) if own > floor else None
        trial_means = compound_runs.mean(axis=1)  # a trial is an independently trained skill: the unit
        wins, losses = int((trial_means > floor).sum()), int((trial_means < floor).sum())
        p = (float(binomtest(wins, wins + losses, 0.5, alternative="greater").pvalue)
             if 0.5 ** (wins + losses) < ALPHA else None)
        checks.append(ConstituentCheck(c.name, floor, own, mine, share, p))
    return Doability(spec.name, arena.name, tuple(checks))
