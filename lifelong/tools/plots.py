"""Figures: training curves, experiment reward curves (Fig. 11 style) and trajectories over an arena (Fig. 10).

matplotlib is imported inside each function (it takes a second), with the non-interactive Agg backend.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np


def scale_label(result: dict) -> str:
    """The scale in a figure's file name, with what sets a run apart from the scale's own: ``-every5000``
    where solve's increment was not one episode (``--increment``), ``-drawn`` where Gaussian skills drew in the
    tests (``--actions drawn``); so that neither overwrites the same scale's default figure."""
    scale, limits = result["scale"], result.get("limits")
    every = "" if limits is None or limits["increment"] == scale["steps"] else f"-every{limits['increment']}"
    return scale["name"] + every + ("" if scale.get("deterministic", True) else "-drawn")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def band(ax, mean: Sequence[float], std: Sequence[float], color: str, label: str | None = None) -> None:
    """A mean line with a ± std band, against 1-based x (episodes)."""
    mean, std = np.asarray(mean, float), np.asarray(std, float)
    x = np.arange(1, len(mean) + 1)
    ax.plot(x, mean, color=color, label=label)
    ax.fill_between(x, mean - std, mean + std, color=color, alpha=0.25)


def _save(fig, path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    _pyplot().close(fig)
    return path


COLORS = ("tab:blue", "tab:red", "tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:olive")


def curves_png(groups: dict[str, Sequence[Sequence[float]]], title: str, path: str | Path) -> Path:
    """One band per group (a task's skills): mean ± std over its training curves (reward per episode)."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6, 3.5))
    for (label, curves), color in zip(groups.items(), COLORS * (len(groups) // len(COLORS) + 1)):
        data = np.array(curves)
        band(ax, data.mean(0), data.std(0), color, f"{label} ({len(curves)} skill{'s' if len(curves) > 1 else ''})")
    ax.set_xlabel("episode")
    ax.set_ylabel("training reward per episode")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def finetune_figure(result: dict, out_dir: str | Path) -> list[Path]:
    """The fine-tuning cost: normalized test reward against the fraction of scratch's steps, a line per start
    and one for learning from scratch with those steps, a panel per compound."""
    plt = _pyplot()
    rows = result["rows"]
    fig, axes = plt.subplots(1, len(rows), figsize=(16, 3.6), squeeze=False)
    x = [100 * f for f in result.get("shares", result["fractions"])]
    for ax, r in zip(axes[0], rows):
        for label, curve in r["curves"].items():
            ax.plot(x, [float("nan") if v is None else v for v in curve], marker="o",
                    color="black" if label == "scratch" else None, linestyle="--" if label == "scratch" else "-",
                    label="from scratch" if label == "scratch" else label)
        ax.axhline(result["target"], color="grey", linewidth=0.8)
        ax.set_title(r["task"])
        ax.set_xlabel("fine-tuning steps, % of scratch's")
    axes[0][0].set_ylabel("normalized test reward")
    axes[0][-1].legend(fontsize=7)
    return [_saved(fig, Path(out_dir) / f"finetune_{scale_label(result)}{result.get('variant', '')}.png")]


def experiment_figures(result: dict, out_dir: str | Path) -> list[Path]:
    """Table III: test reward per episode of scratch vs method 1 per compound (Fig. 11); Table II: training
    curves scaffolded vs Test_Arena_4 per primitive, representation #1; the fine-tuning cost's curves."""
    if result["experiment"] == "finetune":
        return finetune_figure(result, out_dir)
    if result["experiment"] == "stream":
        return [stream_figure(result, out_dir)]
    if result["experiment"] == "limit":
        return [limit_figure(result, out_dir)]
    if result["experiment"] == "kinds":
        return [kinds_figure(result, out_dir)]
    plt = _pyplot()
    rows = result["rows"]
    table3 = result["experiment"] == "table3"
    if table3:
        panels = rows
    else:
        primitives = list(dict.fromkeys(r["task"] for r in rows))
        panels = [next(r for r in rows if r["task"] == p and r["representation"] == 1) for p in primitives]
    fig, axes = plt.subplots(1, len(panels), figsize=(16, 3.6), squeeze=False)
    for ax, r in zip(axes[0], panels):
        if table3:
            for summary, color, label in ((r["scratch"], "tab:red", "learned from scratch"),
                                          (r["variants"]["m1"], "tab:blue", "composed (method 1)")):
                band(ax, summary["points"], summary["band"], color, label)
            ax.set_title(f"{r['task']} = {' ∧ '.join(r['constituents'])}")
            ax.set_xlabel("test episode")
        else:
            for summary, color, label in ((r["scaffolded"], "tab:blue", "scaffolded"),
                                          (r["non_scaffolded"], "tab:red", "Test_Arena_4")):
                band(ax, summary["points"], summary["band"], color, label)
            ax.set_title(f"{r['task']}, representation #1 (training)")
            ax.set_xlabel("episode")
    axes[0][0].set_ylabel("reward per episode")
    axes[0][0].legend(fontsize=8)
    fig.tight_layout()
    name = "table3_fig11" if table3 else "table2_training"  # the scale in the name, as the other experiments'
    return [_save(fig, Path(out_dir) / f"{name}_{scale_label(result)}.png")]


def trajectory_png(world, path: str | Path, caption: list[str] | None = None) -> Path:
    """Robot 0's path over the arena of a world that has run (``lifelong.measure.trials.run_trajectory``), under
    ``caption``'s lines."""
    from lifelong.arenas import save_png

    return save_png(world.spec, path, world.trajectories[0], tuple(world.poses[0]),
                    world.blue[0] if world.has_blue else None, caption)


def stream_figure(result: dict, out_dir: str | Path) -> Path:
    """Cumulative training steps against tasks seen (with the library, from scratch to the same target,
    scratch's full budget) and, beside them, the amortization curve: the cumulative saving against stopping
    scratch, with its 95 % bootstrap band over trials."""
    plt = _pyplot()
    curve = result.get("amortization")
    fig, axes = plt.subplots(1, 2 if curve else 1, figsize=(13 if curve else 8, 4), squeeze=False)
    ax = axes[0][0]
    tasks = [r["task"] for r in result["rows"]]
    x = list(range(1, len(tasks) + 1))
    for arm, color, label in (("library", "tab:blue", "with the library (solve)"),
                              ("scratch", "tab:orange", "from scratch, to the same target"),
                              ("full", "tab:red", "from scratch, full budget")):
        ax.plot(x, result["cumulative"][arm], marker="o", color=color, label=label)
    sparse = [str(i) if i % 5 == 0 or i == 1 else "" for i in x]  # a long stream: every fifth task numbered
    few = len(tasks) <= 12
    ax.set_xticks(x, [f"{i}. {t}" for i, t in zip(x, tasks)] if few else sparse, rotation=30 if few else 0,
                  ha="right" if few else "center")
    ax.set_yscale("log")
    ax.set_xlabel("tasks seen")
    ax.set_ylabel("training steps, mean over trials")
    ax.set_title(f"stream {result['stream']}, scale {scale_label(result)}")
    ax.legend(fontsize=8)
    if curve:
        ax = axes[0][1]
        kept = [c for c in curve if c["saving"] is not None]
        ax.plot([c["tasks"] for c in kept], [c["saving"] for c in kept], marker="o", color="tab:blue",
                label="stopping scratch's steps / the library's")
        banded = [c for c in kept if c["interval"] is not None]
        ax.fill_between([c["tasks"] for c in banded], [c["interval"][0] for c in banded],
                        [c["interval"][1] for c in banded], color="tab:blue", alpha=0.2, label="95 % interval")
        ax.axhline(1.0, color="grey", lw=0.8, ls="--")
        ax.set_xticks(x, [str(i) for i in x] if few else sparse)
        ax.set_xlabel("tasks seen")
        ax.set_ylabel("cumulative saving (x)")
        ax.set_title("the amortization curve")
        ax.legend(fontsize=8)
    return _saved(fig, Path(out_dir) / f"stream_{result['stream']}_{scale_label(result)}.png")


def limit_figure(result: dict, out_dir: str | Path) -> Path:
    """Normalized zero-shot score against the number of constituents: a line per operator (mean over the
    compounds of each n) with a band from their min to max; the best constituent alone and fine-tuning too."""
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(8, 4.5))
    sizes = [b["size"] for b in result["by_size"]]
    labels = [*result["operators"], "best constituent", "fine-tuned"]
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for label, color in zip(labels, colors):
        pts = [(n, b["lines"][label]) for n, b in zip(sizes, result["by_size"])
               if b["lines"][label]["mean"] is not None]
        if not pts:
            continue
        xs = [n for n, _ in pts]
        style = "--" if label in ("best constituent", "fine-tuned") else "-"
        ax.plot(xs, [p["mean"] for _, p in pts], style, marker="o", color=color, label=label)
        ax.fill_between(xs, [p["min"] for _, p in pts], [p["max"] for _, p in pts], color=color, alpha=0.12)
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.axhline(0.0, color="grey", lw=0.8, ls=":")
    ax.set_xticks(sizes)
    ax.set_xlabel("constituents n")
    ax.set_ylabel("normalized: (x − random) / (scratch − random)")
    ax.set_title(f"composition limit {result['limit']}, scale {scale_label(result)}")
    ax.legend(fontsize=8)
    return _saved(fig, Path(out_dir) / f"limit_{result['limit']}_{scale_label(result)}.png")


def kinds_figure(result: dict, out_dir: str | Path) -> Path:
    """Normalized score by kind of compound (groups on the x axis) and operator (a bar each, zero-shot), with
    the best constituent alone beside them."""
    plt = _pyplot()
    groups = list(result["by_kind"])
    labels = sorted({k for g in result["by_kind"].values() for k in g["normalized"] if "fine-tune" not in k})
    labels = [*labels, "best constituent"]
    fig, ax = plt.subplots(figsize=(11, 4.5))
    width = 0.8 / len(labels)
    colors = plt.get_cmap("tab20").colors
    for j, label in enumerate(labels):
        values = [result["by_kind"][g]["best_constituent"] if label == "best constituent"
                  else result["by_kind"][g]["normalized"].get(label) for g in groups]
        xs = [i + (j - len(labels) / 2 + 0.5) * width for i in range(len(groups))]
        ax.bar([x for x, v in zip(xs, values) if v is not None], [v for v in values if v is not None], width,
               color="black" if label == "best constituent" else colors[j % len(colors)], label=label)
    ax.axhline(1.0, color="grey", lw=0.8)
    ax.axhline(0.0, color="grey", lw=0.8, ls=":")
    ax.set_xticks(range(len(groups)))
    ax.set_xticklabels([f"{g}\n({', '.join(result['by_kind'][g]['compounds'])})" for g in groups], fontsize=8)
    ax.set_ylabel("normalized: (x − random) / (scratch − random)")
    ax.set_title(f"zero-shot composition by kind of compound, scale {scale_label(result)}")
    ax.legend(fontsize=7, ncol=2)
    return _saved(fig, Path(out_dir) / f"kinds_{scale_label(result)}.png")


def _saved(fig, path: Path) -> Path:
    """Lay ``fig`` out, write it to ``path`` as PNG (making its folder) and free it."""
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    _pyplot().close(fig)
    return path
