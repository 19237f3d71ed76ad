"""The site's HTML: the index, a page per task, per skill and per experiment. Plain HTML and inline SVG, with
one stylesheet beside them; nothing is fetched, and nothing needs JavaScript.

Every number a page shows carries its exact stored value in a ``data-`` attribute of its element, so a reader
(or a test) can tell a rounded figure from the stored one.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from html import escape

from lifelong.rooms.views import Baseline, SkillInfo, StoredExperiment
from lifelong.tools.site.scores import Best, Score, Scores
from lifelong.tools.site.svg import Edge, Node, Series, line_chart, lineage_graph


def h(value: object) -> str:
    """Text for HTML, quotes included (it goes into attributes too)."""
    return escape(str(value), quote=True)


def slug(name: str) -> str:
    """A file name for ``name`` that any file system takes; names with other characters get a hash of the name
    too, so two names never share a page."""
    safe = re.sub(r"[^A-Za-z0-9_.-]", "_", name)[:60].strip(".") or "_"
    return safe if safe == name else f"{safe}-{hashlib.sha256(name.encode()).hexdigest()[:10]}"


def task_href(name: str, root: str = "../") -> str:
    """A task page's address from a page ``root`` below the site's top (the index is at the top: ``""``)."""
    return f"{root}tasks/{slug(name)}.html"


def skill_href(skill: int, root: str = "../") -> str:
    return f"{root}skills/{skill}.html"


def experiment_href(name: str, root: str = "../") -> str:
    return f"{root}experiments/{slug(name)}.html"


def document(title: str, body: str, generated: str, root: str = "../") -> str:
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{h(title)} · lifelong</title>"
            f'<link rel="stylesheet" href="{root}style.css"></head><body>'
            f'<nav><a href="{root}index.html">skill library</a></nav><main>{body}</main>'
            f'<footer>written by <code>lifelong report --html</code> {h(generated)}</footer></body></html>\n')


def table(header: Sequence[str], rows: Iterable[str], cls: str = "") -> str:
    """``rows`` are ready ``<tr>`` elements; the header is text."""
    head = "".join(f"<th>{h(c)}</th>" for c in header)
    body = "".join(rows)
    return f'<table class="{cls}"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'


def number(value: float | None, name: str, digits: int = 2) -> str:
    """A figure rounded for reading, with its exact value in ``data-NAME``."""
    if value is None:
        return '<span class="none">–</span>'
    return f'<span class="num" data-{name}="{value!r}">{value:.{digits}f}</span>'


def score_cell(score: Score | None) -> str:
    if score is None:
        return '<td class="score none" title="no scratch skill and random baseline on the same test">–</td>'
    interval = ("" if score.interval is None else
                f' <span class="interval" data-low="{score.interval[0]!r}" data-high="{score.interval[1]!r}">'
                f"[{score.interval[0]:.2f}, {score.interval[1]:.2f}]</span>")
    return (f'<td class="score" title="(x − random) / (scratch − random): scratch is skill {score.scratch_skill} '
            f'({score.scratch_mean:.2f}), random {score.random_mean:.2f}; 95 % bootstrap interval over trials">'
            f"{number(score.value, 'normalized')}{interval}</td>")


def _seeds(seeds: list[int] | None) -> str:
    if seeds is None:
        return "not kept"
    if len(seeds) > 3 and seeds == list(range(seeds[0], seeds[0] + len(seeds))):
        return f"{seeds[0]}–{seeds[-1]}"
    return ", ".join(map(str, seeds[:6])) + (f", … ({len(seeds)})" if len(seeds) > 6 else "")


EVALUATION_HEADER = ("skill", "task's reward", "arena", "purpose", "draws", "trials × episodes × steps", "seeds",
                     "reward per episode, mean ± std over trials", "normalized [95 % interval]")


def evaluation_row(skill: SkillInfo, index: int, scores: Scores) -> str:
    e = skill.evaluations[index]
    return (f'<tr class="evaluation" data-skill="{skill.id}" data-index="{index}">'
            f'<td><a href="{skill_href(skill.id)}">skill {skill.id}</a> ({h(skill.task)} v{skill.version})</td>'
            f'<td><a href="{task_href(e.task)}">{h(e.task)}</a></td><td>{h(e.arena)}</td>'
            f"<td>{h(e.purpose or 'not kept')}</td><td>{h(e.draws or 'not kept')}</td>"
            f"<td>{e.trials} × {e.episodes} × {e.steps:,}</td><td>{h(_seeds(e.seeds))}</td>"
            f"<td>{number(e.mean, 'mean')} ± {number(e.std, 'std')}</td>{score_cell(scores.score(skill, index))}</tr>")


def baseline_row(b: Baseline) -> str:
    return (f'<tr class="baseline"><td>random policy</td><td>{h(b.task)}</td><td>{h(b.arena)}</td><td>baseline</td>'
            f"<td>uniform</td><td>{b.trials} × {b.episodes} × {b.steps:,}</td><td>{h(_seeds(b.seeds))}</td>"
            f"<td>{number(b.mean, 'mean')} ± {number(b.std, 'std')}</td><td>0 by definition</td></tr>")


def origin_text(skill: SkillInfo) -> str:
    if skill.origin == "composed":
        return f"composed by {skill.method}" if skill.method not in ("1", "2") else f"composed by method {skill.method}"
    return {"trained": "trained from scratch"}.get(skill.origin, skill.origin)


def budget_text(skill: SkillInfo) -> str:
    run = skill.run
    return "" if run is None else f"{run.episodes} × {run.steps_per_episode:,} steps"


@dataclass(frozen=True)
class TaskEntry:
    """A task as the index and its page show it."""

    name: str
    kind: str
    connective: str
    description: str
    robot: str
    constituents: list[str]
    definition: dict[str, str]
    """Its definition as label → text (reward, features, arenas, ...)."""
    skills: list[SkillInfo]
    measured_kind: dict | None
    builtin: bool
    """Built in and not stored yet."""
    best: Best | None


def _kind_label(task: TaskEntry) -> str:
    if task.kind == "primitive":
        return "primitive"
    return "OR" if task.kind == "or" else f"AND ({task.connective})"


def _measured(kind: dict | None) -> str:
    if not kind:
        return ""
    return f'<span class="measured" title="as lifelong diagnose measured it">{h(kind.get("kind", ""))}</span>'


def _best_cell(task: TaskEntry) -> str:
    best = task.best
    if best is None:
        return "<td>–</td><td class=\"score none\">–</td>"
    return (f'<td><a href="{skill_href(best.skill, "")}" title="chosen by {h(best.basis)}">skill {best.skill}</a></td>'
            + score_cell(best.score))


def _tree(name: str, tasks: dict[str, TaskEntry], seen: tuple[str, ...] = ()) -> str:
    task = tasks.get(name)
    if task is None:
        return f"<li>{h(name)} (not in this library)</li>"
    label = (f'<a href="{task_href(name, "")}">{h(name)}</a> <span class="kind">{h(_kind_label(task))}</span> '
             f"{_measured(task.measured_kind)}"
             + (' <span class="builtin">built in, not stored yet</span>' if task.builtin else ""))
    if name in seen or not task.constituents:
        return f'<li class="task" data-task="{h(name)}">{label}</li>'
    children = "".join(_tree(c, tasks, (*seen, name)) for c in task.constituents)
    return f'<li class="task" data-task="{h(name)}">{label}<ul>{children}</ul></li>'


def index_page(tasks: list[TaskEntry], experiments: list[StoredExperiment], library: str, generated: str) -> str:
    by_name = {t.name: t for t in tasks}
    used = {c for t in tasks for c in t.constituents}
    stored = sum(not t.builtin for t in tasks)
    skills = sum(len(t.skills) for t in tasks)
    body = [f"<h1>Skill library</h1><p class=\"lead\">{h(library)}: {stored} tasks stored, "
            f"{len(tasks) - stored} more built in, {skills} skills, {len(experiments)} experiment results.</p>"]
    if skills == 0:
        body.append('<p class="notice">This knowledge base holds no skills yet. Train one with <code>lifelong train '
                    "p1</code>, or run <code>lifelong demo</code>, then write this site again.</p>")
    for robot in sorted({t.robot for t in tasks}):
        mine = [t for t in tasks if t.robot == robot]
        roots = [t.name for t in mine if t.name not in used]
        rows = []
        for t in mine:
            rows.append(f'<tr class="task-row{" builtin" if t.builtin else ""}" data-task="{h(t.name)}" '
                        f'data-skills="{len(t.skills)}"><td><a href="{task_href(t.name, "")}">{h(t.name)}</a></td>'
                        f"<td>{h(_kind_label(t))}</td><td>{h(' ∧ ' if t.kind == 'and' else ' ∨ ').join(t.constituents)}"
                        f"</td><td>{_measured(t.measured_kind)}</td><td>{h(t.description)}</td>"
                        f"<td>{'built in, not stored yet' if t.builtin else len(t.skills)}</td>{_best_cell(t)}</tr>")
        body.append(f"<h2>{h(robot)}</h2><h3>Tasks as a tree of ANDs and ORs</h3>"
                    f'<ul class="tree">{"".join(_tree(r, by_name) for r in roots)}</ul>'
                    "<h3>Every task</h3>"
                    + table(("task", "kind", "constituents", "measured kind", "description", "skills", "best skill",
                             "its normalized score [95 % interval]"), rows, "tasks"))
    if experiments:
        items = "".join(f'<li><a href="{experiment_href(e.name, "")}">{h(e.name)}</a> ({h(e.experiment)}, '
                        f"{h(e.created_at[:19])})</li>" for e in experiments)
        body.append(f'<h2>Experiments</h2><ul class="experiments">{items}</ul>')
    else:
        body.append("<h2>Experiments</h2><p>None stored: <code>lifelong experiment table3</code> keeps its result in "
                    "the knowledge base it runs on.</p>")
    return document("skill library", "".join(body), generated, root="")


def _lineage(skills: Sequence[SkillInfo], every: dict[int, SkillInfo], own: set[int]) -> tuple[str, int]:
    """The graph of ``skills`` and all their ancestors, and how many parent links it draws."""
    wanted, todo = {}, [k.id for k in skills]
    while todo:
        skill = every.get(todo.pop())
        if skill is None or skill.id in wanted:
            continue
        wanted[skill.id] = skill
        todo.extend(p.skill for p in skill.parents)
    nodes = [Node(k.id, f"{k.task} v{k.version} (skill {k.id})", origin_text(k), skill_href(k.id), k.id in own)
             for k in wanted.values()]
    edges = [Edge(k.id, p.skill, p.role) for k in wanted.values() for p in k.parents if p.skill in wanted]
    return lineage_graph(nodes, edges), len(edges)


def _curves(skills: Sequence[SkillInfo]) -> str:
    series = [Series(f"skill {k.id} ({origin_text(k)})", k.run.episode_rewards, skill_href(k.id))
              for k in skills if k.run is not None and k.run.episode_rewards]
    return line_chart(series, "episode", "training reward per episode")


def task_page(task: TaskEntry, every: dict[int, SkillInfo], baselines: list[Baseline], scores: Scores,
              trajectory: str | None, trajectory_note: str, generated: str) -> str:
    definition = "".join(f"<tr><th>{h(k)}</th><td>{v}</td></tr>" for k, v in task.definition.items())
    body = [f'<h1>{h(task.name)} <span class="kind">{h(_kind_label(task))}</span></h1>'
            f'<p class="lead">{h(task.description)}</p>'
            + (f'<p class="notice">{h(task.name)} is built in: every library has it, and the first run that uses '
               "it stores it. No skill of it is stored yet.</p>" if task.builtin else "")
            + f'<h2>Definition</h2><table class="definition">{definition}</table>']
    own = {k.id for k in task.skills}
    rows = [f'<tr class="skill-row" data-skill="{k.id}"><td><a href="{skill_href(k.id)}">skill {k.id}</a></td>'
            f"<td>v{k.version}</td><td>{h(origin_text(k))}</td><td>{k.representation}</td>"
            f"<td>{h(budget_text(k))}</td><td>{'' if k.seed is None else k.seed}</td><td>{h(k.tag or '')}</td>"
            f"<td>{h(k.created_at[:19])}</td></tr>" for k in task.skills]
    body.append(f"<h2>Skills ({len(task.skills)})</h2>"
                + (table(("skill", "version", "origin", "representation", "budget", "seed", "run tag", "stored"),
                         rows, "skills") if rows else "<p>None yet.</p>"))
    if task.best is not None:
        best = task.best.skill
        body.append(f'<p class="best" data-skill="{best}">Best skill: <a href="{skill_href(best)}">skill {best}</a>, '
                    f"chosen by {h(task.best.basis)}.</p>")
    if task.skills:
        graph, edges = _lineage(task.skills, every, own)
        body.append(f'<h2>Lineage</h2><figure class="lineage" data-edges="{edges}">{graph}<figcaption>Every skill of '
                    f"{h(task.name)} (outlined) with the skills it was made from, down from the oldest: an arrow per "
                    "stored parent link, labelled by its role (constituent: composed from it; fine-tuned-from: its "
                    "start).</figcaption></figure>")
        trained = [k for k in task.skills if k.run is not None]
        body.append("<h2>Training curves</h2><figure>" + _curves(trained)
                    + f"<figcaption>Training reward per episode of each skill of {h(task.name)} that was trained or "
                    "fine-tuned (composed skills have none), as the knowledge base stored it.</figcaption></figure>")
    rows = [evaluation_row(k, i, scores) for k in every.values() for i, e in enumerate(k.evaluations)
            if e.task == task.name]
    rows += [baseline_row(b) for b in baselines if b.task == task.name]
    body.append("<h2>Evaluations on its reward</h2>"
                + (table(EVALUATION_HEADER, rows, "evaluations") if rows else "<p>None stored yet: <code>lifelong "
                   f"evaluate {h(task.name)}</code> tests its newest skill.</p>")
                + "<p class=\"note\">Normalized: (x − random) / (scratch − random), against the task's newest "
                  "skill learned from scratch and the random baseline (<code>lifelong evaluate TASK --random</code>) "
                  "on the same test (arena, episodes, steps, seeds); the interval is a 95 % paired bootstrap over "
                  "trials.</p>")
    if trajectory is not None:
        body.append(f'<h2>Trajectory</h2><figure><img src="{h(trajectory)}" alt="trajectory of skill '
                    f'{task.best.skill if task.best else ""}"><figcaption>{h(trajectory_note)}</figcaption></figure>')
    elif trajectory_note:
        body.append(f'<h2>Trajectory</h2><p class="note">{h(trajectory_note)}</p>')
    return document(task.name, "".join(body), generated)


def _json(value: object) -> str:
    return h(json.dumps(value, sort_keys=True))


def skill_page(skill: SkillInfo, every: dict[int, SkillInfo], children: dict[int, list[tuple[int, str]]],
               scores: Scores, log: str | None, generated: str) -> str:
    run = skill.run
    rows = {
        "task": f'<a href="{task_href(skill.task)}">{h(skill.task)}</a>', "version": f"v{skill.version}",
        "origin": h(origin_text(skill)), "learner": h(skill.hyperparameters.get("learner", "a2c")),
        "architecture": f"<code>{_json(skill.architecture)}</code>",
        "hyperparameters": f"<code>{_json(skill.hyperparameters)}</code>",
        "representation": f"#{skill.representation}: {h(', '.join(skill.features))}",
        "seed": h("" if skill.seed is None else skill.seed), "arena it learned in": h(skill.arena),
        "run tag": h(skill.tag or ""), "actor sha256": f"<code>{h(skill.actor_sha256)}</code>",
        "critic sha256": f"<code>{h(skill.critic_sha256)}</code>",
        "initial networks": h("" if skill.initialization is None else
                              f"initialization {skill.initialization.id}, seed {skill.initialization.seed}"),
        "stored": h(skill.created_at[:19])}
    if skill.coefficients is not None:
        rows["coefficients"] = h(", ".join(f"{c:.3g}" for c in skill.coefficients))
    if skill.fidelity is not None:
        rows["fidelity"] = number(skill.fidelity, "fidelity")
    if run is not None:
        rows["budget"] = h(budget_text(skill))
        rows["wall time"] = f"{number(run.wall_time_s, 'wall-time', 1)} s"
        rows["trained by"] = h(f"lifelong {run.package_version} on {run.machine}")
    if log is not None:
        folder = log.rstrip("/").rsplit("/", 1)[-1]
        rows["training log"] = f'<a href="{h(log)}">{h(folder)}</a> (CSV and TensorBoard events)'
    definition = "".join(f"<tr><th>{h(k)}</th><td>{v}</td></tr>" for k, v in rows.items())
    up = "".join(f'<li><a href="{skill_href(p.skill)}">skill {p.skill}</a> ({h(p.task)} v{p.version}, {h(p.role)})</li>'
                 for p in skill.parents) or "<li>none: learned from scratch</li>"
    down = "".join(f'<li><a href="{skill_href(c)}">skill {c}</a> ({h(every[c].task)} v{every[c].version}, '
                   f"{h(origin_text(every[c]))}, {h(role)})</li>" for c, role in children.get(skill.id, [])) or (
        "<li>none yet</li>")
    graph, edges = _lineage([skill], every, {skill.id})
    body = [f"<h1>Skill {skill.id}: {h(skill.task)} v{skill.version}</h1>"
            f'<p class="lead">{h(origin_text(skill))}</p><table class="definition">{definition}</table>'
            f'<h2>Lineage</h2><h3>Made from</h3><ul class="parents">{up}</ul>'
            f'<h3>Made into</h3><ul class="children">{down}</ul>'
            f'<figure class="lineage" data-edges="{edges}">{graph}<figcaption>Skill {skill.id} and every skill it '
            "descends from.</figcaption></figure>"]
    if run is not None:
        body.append("<h2>Training curve</h2><figure>" + _curves([skill])
                    + f"<figcaption>Training reward per episode over {run.episodes} episodes of "
                      f"{run.steps_per_episode:,} steps.</figcaption></figure>")
    rows_ = [evaluation_row(skill, i, scores) for i in range(len(skill.evaluations))]
    body.append("<h2>Evaluations</h2>" + (table(EVALUATION_HEADER, rows_, "evaluations") if rows_ else
                                          f"<p>None stored: <code>lifelong evaluate {skill.id}</code>.</p>"))
    return document(f"skill {skill.id}", "".join(body), generated)


FIGURE_CAPTIONS = {
    "table2": "Training reward per episode of each primitive, scaffolded against learned in the test arena "
              "(representation #1; mean ± std over trials).",
    "table3": "Test reward per episode of each compound learned from scratch and composed by method 1 (mean ± std "
              "over trials), as the paper's Fig. 11.",
    "finetune": "Normalized test reward against the share of scratch's steps spent fine-tuning: a line per "
                "composed start, and scratch trained with the same steps; the grey line is the target.",
    "stream": "Cumulative training steps (log scale, means over trials) against the tasks seen: with the library, "
              "from scratch to the same target, and scratch's full budget.",
    "limit": "Normalized zero-shot score against the number of constituents: a line per operator (the mean over "
             "the compounds of each size, a band from their min to max), the best constituent alone and fine-tuning.",
    "kinds": "Normalized zero-shot score by kind of compound, a bar per operator, beside the best constituent alone.",
}
"""What each experiment's figure shows (lifelong.tools.plots draws them)."""


def experiment_page(stored: StoredExperiment, caption: str, header: Sequence[str], rows: Sequence[Sequence[str]],
                    figures: Sequence[str], generated: str, root: str = "../") -> str:
    result = stored.result
    scale = result.get("scale", {})
    body_rows = "".join("<tr>" + "".join(f"<td>{h(c)}</td>" for c in row) + "</tr>" for row in rows)
    what = FIGURE_CAPTIONS.get(stored.experiment, "")
    pictures = "".join(f'<figure><img src="{h(f)}" alt="{h(stored.name)} figure"><figcaption>{h(what)} '
                       f"{h(caption)}</figcaption></figure>" for f in figures)
    facts = {"experiment": stored.experiment, "scale": scale.get("name", ""), "robot": scale.get("robot", ""),
             "trials": scale.get("trials", ""), "wall time": f"{result.get('wall_time_s', 0):.0f} s",
             "stored": stored.created_at[:19]}
    definition = "".join(f"<tr><th>{h(k)}</th><td>{h(v)}</td></tr>" for k, v in facts.items())
    body = (f"<h1>{h(stored.name)}</h1><table class=\"definition\">{definition}</table>"
            f'<h2>Table</h2><p class="caption">{h(caption)}</p>'
            + table(header, [body_rows], "experiment") + (f"<h2>Figures</h2>{pictures}" if pictures else "")
            + f'<p><a href="{h(slug(stored.name))}.json">The result as JSON</a> (what <code>--json</code> '
              "printed).</p>")
    return document(stored.name, body, generated, root)
