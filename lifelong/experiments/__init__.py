"""The paper's experiments: Table II (primitives, scaffolded vs non-scaffolded) and Table III (compound tasks,
composed vs learned from scratch), with their Mann-Whitney tests, effect sizes and Fig. 11-style figures.

Every run is a scheduler job whose skill is stored under a stable tag (``quick/C1/scratch/t3``); a rerun looks
tags and stored evaluations up first, so an interrupted experiment resumes where it stopped and a finished
one only re-renders.

- :mod:`~lifelong.experiments.scales`: the quick and paper scales.
- :mod:`~lifelong.experiments.keys`: run tags and test-group keys.
- :mod:`~lifelong.experiments.runner`: training tagged runs and the shared test phase.
- :mod:`~lifelong.experiments.primitives` (Table II), :mod:`~lifelong.experiments.compounds` (Table III),
  :mod:`~lifelong.experiments.finetune` (the cost of fine-tuning each start),
  :mod:`~lifelong.experiments.stream` (a lifelong task stream, with the library vs from scratch),
  :mod:`~lifelong.experiments.limit` (ANDs of n primitives: where averaging stops working),
  :mod:`~lifelong.experiments.kinds` (complementary, contradictory and disjoint compounds, and ORs).
- :mod:`~lifelong.experiments.render`: text, Markdown; figures are in :mod:`lifelong.tools.plots`.
"""

from __future__ import annotations

from pathlib import Path

from lifelong.experiments.compounds import FINE_TUNE_SHARES, table3
from lifelong.experiments.finetune import finetune_cost
from lifelong.experiments.keys import CompoundKey, Group, PrimitiveKey, RunTag
from lifelong.experiments.kinds import kinds
from lifelong.experiments.limit import limit, read_limit
from lifelong.experiments.primitives import table2
from lifelong.experiments.render import markdown, result_name, table
from lifelong.experiments.runner import COMPOUNDS, EVAL_SEED, PRIMITIVES, Experiment
from lifelong.experiments.scales import SCALES, Scale, scale_named, with_actions, with_first_seed, with_trials
from lifelong.experiments.stats import ALPHA, one_sided_mwu, over_random, over_scratch, summary
from lifelong.experiments.stream import read_stream, stream


def figures(result: dict, out_dir: str | Path) -> list[Path]:
    """Reward curves with a std band (Fig. 11 for Table III, training curves for Table II), as PNG."""
    from lifelong.tools.plots import experiment_figures

    return experiment_figures(result, out_dir)


__all__ = ["ALPHA", "COMPOUNDS", "EVAL_SEED", "FINE_TUNE_SHARES", "PRIMITIVES", "SCALES", "CompoundKey",
           "Experiment", "Group", "PrimitiveKey", "RunTag", "Scale", "figures", "finetune_cost", "kinds", "markdown",
           "limit", "one_sided_mwu", "over_random", "over_scratch", "read_limit", "read_stream", "result_name",
           "scale_named", "stream", "summary", "table", "table2", "table3", "with_actions", "with_first_seed",
           "with_trials"]
