"""The paper's experiments: Table II (primitives, scaffolded vs non-scaffolded) and Table III (compound tasks,
composed vs learned from scratch), with their Mann-Whitney tests, effect sizes and Fig. 11-style figures.

Every run is a scheduler job whose skill is stored under a stable tag (``table3/quick/C1/scratch/t3``); a rerun
looks tags and stored evaluations up first, so an interrupted experiment resumes where it stopped and a
finished one only re-renders.
"""

from __future__ import annotations

import multiprocessing
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from lifelong.agents.a2c import A2CConfig, Budget
from lifelong.errors import InputError
from lifelong.evaluation import RANDOM, Policy, evaluate_trials
from lifelong.library import Library
from lifelong.representation import FULL, TASK_SPECIFIC
from lifelong.scheduler import parallel_map
from lifelong.tasks import NON_SCAFFOLDED_ARENA, TaskSpec

ALPHA = 0.05
PRIMITIVES = ("p1", "p2", "p3")
COMPOUNDS = ("C1", "C2", "C3", "C4")
EVAL_SEED = 50_000
"""Test-phase seeds: trial i starts from seed 50,000 + i, for every policy compared (same starts)."""


@dataclass(frozen=True)
class Scale:
    """How big an experiment is, and the learner settings that suit that size. ``paper``: 50 x 20,000 steps,
    10 trials, tests of 50 x 20,000 steps."""

    name: str
    episodes: int
    steps: int
    trials: int
    test_episodes: int
    test_steps: int
    n_steps: int = A2CConfig.n_steps
    """Steps per robot between updates. The paper scale uses 32: with 10x the steps, longer rollouts made the
    compound learners far better (docs/results.md); at the quick scale 32 leaves too few updates for p2."""
    gamma: float = A2CConfig.gamma
    """Discount, 0.9 at both scales. ``lifelong experiment --gamma`` overrides it (0.97 at the paper scale made
    3 of 10 p2 runs collapse and did not stop C1 skills getting trapped in black: docs/results.md)."""

    @property
    def budget(self) -> Budget:
        return Budget(self.episodes, self.steps)

    @property
    def config(self) -> A2CConfig:
        return A2CConfig(n_steps=self.n_steps, gamma=self.gamma)


SCALES = {
    "quick": Scale("quick", 20, 5_000, 5, 20, 1_000),
    "paper": Scale("paper", 50, 20_000, 10, 50, 20_000, n_steps=32),
}


def scale_named(name: str, gamma: float | None = None) -> Scale:
    """The scale ``name``; with another ``gamma``, renamed (``paper-gamma0.97``) so that its runs are stored
    apart from the scale's own and both can share one knowledge base."""
    if name not in SCALES:
        raise InputError(f"unknown scale {name!r}: choose one of {', '.join(SCALES)}")
    scale = SCALES[name]
    if gamma is None or gamma == scale.gamma:
        return scale
    other = replace(scale, name=f"{name}-gamma{gamma:g}", gamma=gamma)
    _ = other.config  # a gamma out of range fails here, as in every run, before anything is trained
    return other


# --- statistics -----------------------------------------------------------------------------------------------


def one_sided_mwu(lower: Sequence[float], higher: Sequence[float]) -> dict:
    """Mann-Whitney U with H1: ``lower`` < ``higher`` (so H0: ``lower`` >= ``higher``), plus the effect size
    A = P(higher > lower) + P(tie)/2 (Vargha-Delaney; 0.5 is no effect)."""
    from scipy.stats import mannwhitneyu  # scipy.stats takes a second to import: only here

    result = mannwhitneyu(higher, lower, alternative="greater")
    a = float(result.statistic) / (len(lower) * len(higher))
    return {"u": float(result.statistic), "p_value": float(result.pvalue), "reject_h0": bool(result.pvalue < ALPHA),
            "effect_a": a}


def _summary(per_trial: np.ndarray) -> dict:
    """Mean and std over trials of each trial's average reward per episode; the per-episode points averaged
    over trials (what the paper's tests compare)."""
    trial_means = per_trial.mean(axis=1)
    return {"mean": float(trial_means.mean()), "std": float(trial_means.std()),
            "points": per_trial.mean(axis=0).tolist(), "band": per_trial.std(axis=0).tolist()}


# --- runs -------------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Run:
    tag: str
    task: str
    representation: int
    scaffolded: bool
    seed: int


class _Experiment:
    def __init__(self, lib: Library, scale: Scale, executor: str, workers: int | None) -> None:
        self.lib, self.scale, self.executor, self.workers = lib, scale, executor, workers
        lib.add_builtin_tasks()

    def train(self, runs: Sequence[_Run]) -> dict[str, int]:
        """Train every run whose tag is not stored yet (in parallel); return tag -> skill id for all."""
        return self.lib.train_tagged([(r.tag, r.task, r.representation, r.scaffolded, r.seed) for r in runs],
                                     self.scale.budget, self.executor, self.workers, self.scale.config)

    def primitive_runs(self, representation: int, scaffolded: bool) -> list[_Run]:
        where = "scaffolded" if scaffolded else "non-scaffolded"
        return [_Run(f"{self.scale.name}/{p}/{where}/rep{representation}/t{i}", p, representation, scaffolded, i)
                for p in PRIMITIVES for i in range(self.scale.trials)]

    def test(self, groups: dict[str, tuple[str, list[int | None]]], arena: str = NON_SCAFFOLDED_ARENA
             ) -> dict[str, np.ndarray]:
        """Test-phase per-episode rewards (trials x episodes) for each group: (task whose reward counts,
        skill id per trial, or None for the random policy). Stored evaluations are reused."""
        s = self.scale
        seeds = [EVAL_SEED + i for i in range(s.trials)]
        out: dict[str, np.ndarray] = {}
        pending: dict[str, list[str]] = {}  # task -> keys of the groups still to test on its reward
        for key, (task, skills) in groups.items():
            cached = [self.lib.stored_evaluation(k, task, arena, s.test_episodes, s.test_steps, [seed])
                      for k, seed in zip(skills, seeds)]
            if all(c is not None for c in cached):
                out[key] = np.array([c[0] for c in cached])
            else:
                pending.setdefault(task, []).append(key)
        # a trial depends only on its policy and seed (lifelong.evaluation), so the test phase is cut into equal
        # shares of trials, one per worker; each runs its part of each task's trials in one batched world
        trials = [(task, RANDOM if k is None else self.lib.policy(k), seed)
                  for task, keys in pending.items() for key in keys for k, seed in zip(groups[key][1], seeds)]
        shares = _shares(trials, self.workers or multiprocessing.cpu_count())
        jobs = [[(self.lib.task(task), [p for _, p, _ in part], [seed for *_, seed in part], arena,
                  s.test_episodes, s.test_steps) for task, part in share] for share in shares]
        rows = [row for share in parallel_map(_run_tests, jobs, self.executor, self.workers) for row in share]
        for key in (key for keys in pending.values() for key in keys):
            out[key], rows = np.array(rows[:s.trials]), rows[s.trials:]
            task, skills = groups[key]
            for k, seed, row in zip(skills, seeds, out[key].tolist()):
                if k is not None:
                    self.lib.store_evaluation(k, task, arena, [row], [seed], s.test_steps)
        return out


def _shares(trials: list[tuple[str, Policy, int]], workers: int) -> list[list[tuple[str, list]]]:
    """``trials`` cut, in order, into at most ``workers`` shares of (nearly) equal length, each a list of
    (task, its trials in this share)."""
    size = -(-len(trials) // workers)
    shares = []
    for start in range(0, len(trials), size):
        share: list[tuple[str, list]] = []
        for trial in trials[start:start + size]:
            if not share or share[-1][0] != trial[0]:
                share.append((trial[0], []))
            share[-1][1].append(trial)
        shares.append(share)
    return shares


def _run_tests(job: list[tuple[TaskSpec, list[Policy], list[int], str, int, int]]) -> list[list[float]]:
    """Per-episode rewards of every trial of a share, batch after batch."""
    from arenas import load_arena

    rows = []
    for task, policies, seeds, arena, episodes, steps in job:
        rows += evaluate_trials(policies, task.reward_function(), load_arena(arena), episodes, steps, EVAL_SEED,
                                seeds).per_trial
    return rows


# --- Table II ---------------------------------------------------------------------------------------------------


def table2(lib: Library, scale: str = "quick", executor: str = "process", workers: int | None = None,
           gamma: float | None = None) -> dict:
    """p1-p3 x {scaffolded, non-scaffolded Test_Arena_4} x {representation #1, #2}, as the paper frames it:
    average training reward per episode, Mann-Whitney on the per-episode points averaged over trials
    (H0: non-scaffolded >= scaffolded), plus each skill tested in Test_Arena_4 on the same seeds."""
    exp, start = _Experiment(lib, scale_named(scale, gamma), executor, workers), time.perf_counter()
    runs = [r for rep in (FULL, TASK_SPECIFIC) for scaf in (True, False) for r in exp.primitive_runs(rep, scaf)]
    ids = exp.train(runs)
    curves = {r.tag: lib.training_curve(ids[r.tag]) for r in runs}
    groups = {f"{r.task}/{r.tag.split('/')[2]}/rep{r.representation}": (r.task, []) for r in runs}
    for r in runs:
        groups[f"{r.task}/{r.tag.split('/')[2]}/rep{r.representation}"][1].append(ids[r.tag])
    tested = exp.test(groups)
    def curve(p: str, rep: int, where: str) -> np.ndarray:
        return np.array([curves[r.tag] for r in runs
                         if r.task == p and r.representation == rep and r.tag.split("/")[2] == where])

    rows = []
    for p in PRIMITIVES:
        for rep in (FULL, TASK_SPECIFIC):
            scaf, non = _summary(curve(p, rep, "scaffolded")), _summary(curve(p, rep, "non-scaffolded"))
            rows.append({
                "task": p, "representation": rep, "scaffolded": scaf, "non_scaffolded": non,
                "mwu": one_sided_mwu(non["points"], scaf["points"]),
                "test_scaffolded": _summary(tested[f"{p}/scaffolded/rep{rep}"]),
                "test_non_scaffolded": _summary(tested[f"{p}/non-scaffolded/rep{rep}"])})
    return {"experiment": "table2", "scale": asdict(exp.scale), "rows": rows,
            "wall_time_s": time.perf_counter() - start}


# --- Table III --------------------------------------------------------------------------------------------------

COMPOSED = (("m1", "1", FULL), ("m2", "2", TASK_SPECIFIC), ("task-arithmetic", "task-arithmetic", FULL),
            ("ensemble", "ensemble", FULL))
FINE_TUNE_SHARES = (0.1, 0.2)


def table3(lib: Library, scale: str = "quick", executor: str = "process", workers: int | None = None,
           gamma: float | None = None) -> dict:
    """C1-C4 learned from scratch in their training arenas vs composed from primitives learned in their
    scaffolds (methods 1, 2, task arithmetic, ensemble), all tested in Test_Arena_4 on the same seeds, with a
    random policy, each constituent alone and the method-1 skill fine-tuned with 10 % and 20 % of the scratch
    budget. Mann-Whitney as the paper frames it (H0: scratch > composed)."""
    exp, start = _Experiment(lib, scale_named(scale, gamma), executor, workers), time.perf_counter()
    s = exp.scale
    prim = exp.train([r for rep in (FULL, TASK_SPECIFIC) for r in exp.primitive_runs(rep, True)])
    scratch = exp.train([_Run(f"{s.name}/{c}/scratch/t{i}", c, FULL, True, i) for c in COMPOUNDS
                         for i in range(s.trials)])
    groups: dict[str, tuple[str, list[int | None]]] = {}
    for c in COMPOUNDS:
        parts = lib.task(c).constituent_names
        groups[f"{c}/scratch"] = (c, [scratch[f"{s.name}/{c}/scratch/t{i}"] for i in range(s.trials)])
        groups[f"{c}/random"] = (c, [None] * s.trials)
        for p in parts:
            groups[f"{c}/{p} alone"] = (c, [prim[f"{s.name}/{p}/scaffolded/rep1/t{i}"] for i in range(s.trials)])
        for label, method, rep in COMPOSED:
            skills = []
            for i in range(s.trials):
                tag = f"{s.name}/{c}/composed-{label}/t{i}"
                sid = lib.skill_id_by_tag(tag)
                if sid is None:
                    sid = lib.compose_skills(c, [prim[f"{s.name}/{p}/scaffolded/rep{rep}/t{i}"] for p in parts],
                                             method, tag=tag)
                skills.append(sid)
            groups[f"{c}/{label}"] = (c, skills)
    todo = []
    for c in COMPOUNDS:
        for share in FINE_TUNE_SHARES:
            episodes = max(1, round(share * s.episodes))
            for i, base in enumerate(groups[f"{c}/m1"][1]):
                tag = f"{s.name}/{c}/fine-tuned-{share:.0%}/t{i}"
                if lib.skill_id_by_tag(tag) is None:
                    todo.append((base, Budget(episodes, s.steps), i, tag))
    lib.fine_tune_many(todo, executor, workers)
    for c in COMPOUNDS:
        for share in FINE_TUNE_SHARES:
            tags = [f"{s.name}/{c}/fine-tuned-{share:.0%}/t{i}" for i in range(s.trials)]
            groups[f"{c}/m1 + fine-tune {share:.0%}"] = (c, [lib.skill_id_by_tag(t) for t in tags])
    tested = exp.test(groups)
    rows = []
    for c in COMPOUNDS:
        scr = _summary(tested[f"{c}/scratch"])
        rand = _summary(tested[f"{c}/random"])
        alone = {k.split("/")[1]: _summary(v) for k, v in tested.items()
                 if k.startswith(f"{c}/") and k.endswith(" alone")}
        best_alone = max(alone.values(), key=lambda x: x["mean"])
        variants = {}
        for key in [k for k in tested if k.startswith(f"{c}/")]:
            label = key.split("/", 1)[1]
            if label in ("scratch", "random") or label.endswith(" alone"):
                continue
            summary = _summary(tested[key])
            variants[label] = summary | {
                "mwu": one_sided_mwu(scr["points"], summary["points"]),
                "ratio": summary["mean"] / scr["mean"] if scr["mean"] else None,
                "over_random_ratio": _over_random(summary["mean"], scr["mean"], rand["mean"])}
        rows.append({"task": c, "constituents": list(lib.task(c).constituent_names),
                     "scratch_training": _summary(np.array([lib.training_curve(k) for k in groups[f"{c}/scratch"][1]])),
                     "scratch": scr, "random": rand, "alone": alone, "variants": variants,
                     "best_constituent_over_random_ratio": _over_random(best_alone["mean"], scr["mean"],
                                                                        rand["mean"])})
    return {"experiment": "table3", "scale": asdict(s), "rows": rows, "wall_time_s": time.perf_counter() - start}


def _over_random(value: float, reference: float, random: float) -> float | None:
    """(value - random) / (reference - random): a ratio that stays meaningful when rewards are negative."""
    return (value - random) / (reference - random) if reference != random else None


# --- rendering ----------------------------------------------------------------------------------------------------


def _pm(s: dict) -> str:
    return f"{s['mean']:.0f} ± {s['std']:.0f}"


def _test(m: dict) -> str:
    return f"p = {m['p_value']:.2f}, {'reject' if m['reject_h0'] else 'fail to reject'} H0, A = {m['effect_a']:.2f}"


def table(result: dict) -> tuple[str, list[str], list[list[str]]]:
    """The experiment's table as (caption, header, rows) of text: what Markdown and the CLI's table render."""
    s = result["scale"]
    caption = (f"Scale {s['name']}: {s['episodes']} x {s['steps']} training steps, {s['trials']} trials; tests "
               f"{s['test_episodes']} x {s['test_steps']} steps in Test_Arena_4. "
               f"Wall time {result['wall_time_s']:.0f} s.")
    if result["experiment"] == "table2":
        header = ["task", "rep", "training, scaffolded", "training, Test_Arena_4",
                  "Mann-Whitney (H0: non-scaffolded ≥ scaffolded)", "test in TA4: scaffolded skill",
                  "test in TA4: non-scaffolded skill"]
        rows = [[r["task"], f"#{r['representation']}", _pm(r["scaffolded"]), _pm(r["non_scaffolded"]),
                 _test(r["mwu"]), _pm(r["test_scaffolded"]), _pm(r["test_non_scaffolded"])] for r in result["rows"]]
        return caption, header, rows
    header = ["task", "policy", "test reward per episode", "vs scratch (H0: scratch > it)", "ratio to scratch",
              "(x − random) / (scratch − random)"]
    rows = []

    def num(value: float | None) -> str:
        return "" if value is None else f"{value:.2f}"

    for r in result["rows"]:
        rand = r["random"]["mean"]
        rows.append([r["task"], f"scratch (training: {_pm(r['scratch_training'])})", _pm(r["scratch"]), "",
                     "1.00", "1.00"])
        for label, v in r["variants"].items():
            rows.append([r["task"], label, _pm(v), _test(v["mwu"]), num(v["ratio"]), num(v["over_random_ratio"])])
        for p, v in r["alone"].items():
            rows.append([r["task"], p, _pm(v), "", "", num(_over_random(v["mean"], r["scratch"]["mean"], rand))])
        rows.append([r["task"], "random", _pm(r["random"]), "", "", "0.00"])
    return caption, header, rows


def markdown(result: dict) -> str:
    """The experiment's table as Markdown."""
    caption, header, rows = table(result)
    lines = [f"| {' | '.join(header)} |", f"|{' --- |' * len(header)}"]
    lines += [f"| {' | '.join(row)} |" for row in rows]
    return caption + "\n\n" + "\n".join(lines) + "\n"


def figures(result: dict, out_dir: str | Path) -> list[Path]:
    """Reward curves with a std band (Fig. 11 for Table III, training curves for Table II), as PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    rows = result["rows"]
    fig, axes = plt.subplots(1, len(rows) if result["experiment"] == "table3" else 3, figsize=(16, 3.6),
                             squeeze=False)
    def band(ax, s: dict, color: str, label: str) -> None:
        x = np.arange(1, len(s["points"]) + 1)
        m, sd = np.array(s["points"]), np.array(s["band"])
        ax.plot(x, m, color=color, label=label)
        ax.fill_between(x, m - sd, m + sd, color=color, alpha=0.25)

    if result["experiment"] == "table3":
        for ax, r in zip(axes[0], rows):
            band(ax, r["scratch"], "tab:red", "learned from scratch")
            band(ax, r["variants"]["m1"], "tab:blue", "composed (method 1)")
            ax.set_title(f"{r['task']} = {' ∧ '.join(r['constituents'])}")
            ax.set_xlabel("test episode")
        axes[0][0].set_ylabel("reward per episode")
        name = "table3_fig11.png"
    else:
        for ax, p in zip(axes[0], PRIMITIVES):
            r = next(x for x in rows if x["task"] == p and x["representation"] == FULL)
            band(ax, r["scaffolded"], "tab:blue", "scaffolded")
            band(ax, r["non_scaffolded"], "tab:red", "Test_Arena_4")
            ax.set_title(f"{p}, representation #1 (training)")
            ax.set_xlabel("episode")
        axes[0][0].set_ylabel("reward per episode")
        name = "table2_training.png"
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    path = out_dir / name
    fig.savefig(path, dpi=110)
    plt.close(fig)
    paths.append(path)
    return paths
