"""An experiment's result as text: (caption, header, rows) that the CLI's rich table and Markdown both render.
Running an experiment is elsewhere; this only reads its plain-data result (what ``--json`` prints)."""

from __future__ import annotations

from lifelong.arenas.robot_files import EPUCK
from lifelong.experiments.runner import suite
from lifelong.experiments.stats import over_random
from lifelong.tools.plots import scale_label


def _pm(s: dict) -> str:
    return f"{s['mean']:.0f} ± {s['std']:.0f}"


def _test(m: dict) -> str:
    """The one-sided test's answer: p, yes (H0 rejected at ALPHA) or no, and the effect size A."""
    return f"p = {m['p_value']:.2f}: {'yes' if m['reject_h0'] else 'no'}, A = {m['effect_a']:.2f}"


def _acting(scale: dict) -> str:
    """What a caption adds where Gaussian skills drew their actions in the tests (``--actions drawn``)."""
    return "" if scale.get("deterministic", True) else ", Gaussian skills drawing their actions"


def _num(value: float | None) -> str:
    return "" if value is None else f"{value:.2f}"


def result_name(result: dict) -> str:
    """The name an experiment's result is kept under (``table3-quick``, ``stream-paper-quick-every5000``): what
    sets its runs apart, as its figures' file names say it, so that a rerun of the same one replaces it."""
    experiment, label = result["experiment"], scale_label(result)
    if experiment in ("stream", "limit"):
        return f"{experiment}-{result[experiment]}-{label}"
    return f"{experiment}-{label}{result.get('variant', '')}"


def table(result: dict) -> tuple[str, list[str], list[list[str]]]:
    """The experiment's table as (caption, header, rows) of text."""
    s = result["scale"]
    where = suite(s.get("robot", EPUCK)).test_arena
    caption = (f"Scale {s['name']}: {s['episodes']} x {s['steps']} training steps, {s['trials']} trials; tests "
               f"{s['test_episodes']} x {s['test_steps']} steps{_acting(s)} in {where}. "
               f"Wall time {result['wall_time_s']:.0f} s.")
    if result["experiment"] == "finetune":
        caption = (f"Scale {s['name']}: scratch {s['episodes']} x {s['steps']} steps, {s['trials']} trials; tests "
                   f"{s['test_episodes']} x {s['test_steps']} steps{_acting(s)} in {where}; normalized (x − random) / "
                   f"(scratch − random) after fine-tuning with a fraction of scratch's steps"
                   f"{_fine_tuning(result.get('fine_tuning') or {})}. Wall time {result['wall_time_s']:.0f} s.")
        shares = result.get("shares", result["fractions"])  # the shares of scratch's steps trained
        header = ["task", "start", *(f"{f:.0%}" for f in shares), f"reaches {result['target']:.2f} at"]
        rows = []
        for r in result["rows"]:
            for label, curve in r["curves"].items():
                at = r["reaches_target_at"][label]
                rows.append([r["task"], "from scratch" if label == "scratch" else label, *(_num(v) for v in curve),
                             f"not within {shares[-1]:.0%}" if at is None else f"{at:.0%}"])
        return caption, header, rows
    if result["experiment"] == "stream":
        return _stream_table(result)
    if result["experiment"] == "limit":
        return _limit_table(result)
    if result["experiment"] == "kinds":
        return _kinds_table(result)
    if result["experiment"] == "table2":
        short = "TA4" if where == "Test_Arena_4" else where
        header = ["task", "rep", "training, scaffolded", f"training, {where}",
                  "scaffolded trains better? (one-sided Mann-Whitney)", f"test in {short}: scaffolded skill",
                  f"test in {short}: non-scaffolded skill"]
        rows = [[r["task"], f"#{r['representation']}", _pm(r["scaffolded"]), _pm(r["non_scaffolded"]),
                 _test(r["mwu"]), _pm(r["test_scaffolded"]), _pm(r["test_non_scaffolded"])] for r in result["rows"]]
        return caption, header, rows
    header = ["task", "policy", "test reward per episode", "normalized: (x − random) / (scratch − random)",
              "better than scratch? (one-sided Mann-Whitney)", "ratio to scratch"]
    rows = []
    for r in result["rows"]:
        rand = r["random"]["mean"]
        rows.append([r["task"], f"scratch (training: {_pm(r['scratch_training'])})", _pm(r["scratch"]), "1.00", "",
                     "1.00"])
        for label, v in r["variants"].items():
            rows.append([r["task"], label, _pm(v), _num(v["over_random_ratio"]), _test(v["mwu"]), _num(v["ratio"])])
        for label, reason in r.get("refused", {}).items():
            rows.append([r["task"], label, "refused", "", reason, ""])
        for p, v in r["alone"].items():
            rows.append([r["task"], p, _pm(v), _num(over_random(v["mean"], r["scratch"]["mean"], rand)), "", ""])
        rows.append([r["task"], "random", _pm(r["random"]), "0.00", "", ""])
    return caption, header, rows


def _stream_table(result: dict) -> tuple[str, list[str], list[list[str]]]:
    s, lim = result["scale"], result["limits"]
    ft = result["forward_transfer"]
    caption = (f"Stream {result['stream']} at scale {s['name']}, {s['trials']} trials: target {result['target']:.2f} "
               f"of scratch's {lim['cap']:,}-step budget on each task's check; increments of {lim['increment']:,} "
               f"steps. Training steps, mean over trials: with the library {result['totals']['library']:,.0f}, "
               f"from scratch to the same target {result['totals']['scratch']:,.0f} "
               f"({_num(result['ratio_scratch_to_library'])}x{_within(result, 'saving', 'x')}), scratch's full "
               f"budget {result['totals']['full']:,.0f} ({_num(result['ratio_full_to_library'])}x). Forward "
               f"transfer {_num(ft)}{_within(result, 'forward_transfer')}.{_stream_extras(result)} Final tests "
               f"{s['test_episodes']} x {s['test_steps']} steps{_acting(s)}, normalized (x − random) / "
               f"(full-budget scratch − random). Wall time {result['wall_time_s']:.0f} s.")
    header = ["#", "task", "library: how", "library steps", "scratch steps", "cumulative, library / scratch / full",
              "final, library", "final, scratch", "forward transfer"]
    checked = any(r.get("doable") for r in result["rows"])
    if checked:
        header.append("doable")
    rows = []
    for r, lib_c, scr_c, full_c in zip(result["rows"], *(result["cumulative"][a] for a in ("library", "scratch",
                                                                                              "full"))):
        how = ", ".join(f"{k} {v}" for k, v in r["how"].items())
        rows.append([str(r["position"] + 1), r["task"], how, f"{r['steps']['library']:,.0f}",
                     f"{r['steps']['scratch']:,.0f}", f"{lib_c:,.0f} / {scr_c:,.0f} / {full_c:,.0f}",
                     _num(r["normalized"]["library"]), _num(r["normalized"]["scratch"]),
                     _num(r["forward_transfer"]), *([_doable(r.get("doable"))] if checked else [])])
    return caption, header, rows


def _doable(check: dict | None) -> str:
    """``yes``, ``no: p1, seek-light`` (the constituents the compound's scratch skill misses) or blank."""
    if not check:
        return ""
    return "yes" if check["ok"] else "no: " + ", ".join(c["task"] for c in check["constituents"] if
                                                        not _done(c))


def _done(c: dict) -> bool:
    from lifelong.experiments.doable import ConstituentCheck

    return ConstituentCheck(**c).done


def _within(result: dict, name: str, unit: str = "") -> str:
    """``, 95 % interval 1.2x to 1.6x``: a stream's bootstrap interval of one figure, where it has one."""
    interval = result.get("intervals", {}).get(name)
    return "" if interval is None else f"; 95 % interval {_num(interval[0])}{unit} to {_num(interval[1])}{unit}"


def _stream_extras(result: dict) -> str:
    """What a stream adds to its caption: the zero-shot hit rate, what solve paid twice, degenerate compounds."""
    finals = {arm: [r["normalized"][arm] for r in result["rows"] if r["normalized"][arm] is not None]
              for arm in ("library", "scratch")}
    out = (f" Finals at least 0.9: the library's {sum(x >= 0.9 for x in finals['library'])} of "
           f"{len(finals['library'])}, scratch's {sum(x >= 0.9 for x in finals['scratch'])} of "
           f"{len(finals['scratch'])}.")
    zero = result.get("zero_shot")
    if zero and zero["tried"]:
        ops = ", ".join(f"m{op} {h['met']} of {h['tried']}" if op in ("1", "2") else f"{op} {h['met']} of {h['tried']}"
                        for op, h in sorted(zero["by_operator"].items()))
        out += (f" Zero-shot hit rate: {zero['met']} of {zero['tried']} compound trials met their target with no "
                f"training ({zero['met'] / zero['tried']:.0%}; composed: {ops}; a constituent alone: "
                f"{zero['alone_met']}).")
    if "abandoned" in result:
        out += (f" Fine-tuning abandoned for scratch: {result['abandoned']:,.0f} steps a trial "
                f"({result['abandoned'] / result['totals']['library']:.0%} of the library's)."
                if result["totals"]["library"] else "")
    degenerate = result.get("degenerate", [])
    if degenerate:
        out += (f" DEGENERATE, {len(degenerate)} compounds whose full-budget scratch skill does not earn every "
                "constituent's reward well above the random policy's in their arena (column doable: the "
                "constituents it misses; the data says why): "
                + ", ".join(d["task"] for d in degenerate) + ".")
    if result.get("ratio_doable"):
        out += (" Saving over the compounds that are not degenerate and the primitives: "
                f"{_num(result['ratio_doable'])}x.")
    return out


def _limit_table(result: dict) -> tuple[str, list[str], list[list[str]]]:
    s = result["scale"]
    increment = result.get("limits", {}).get("increment", s["steps"])  # results before --increment: an episode
    caption = (f"Composition limit {result['limit']} at scale {s['name']}: scratch {s['episodes']} x {s['steps']} "
               f"steps, {s['trials']} trials; tests {s['test_episodes']} x {s['test_steps']} steps{_acting(s)} in each "
               "compound's test arena; normalized (x − random) / (scratch − random). Fine-tuning: solve's best "
               f"zero-shot start, in increments of {increment:,} steps, to {result['target']:.2f} of scratch on "
               f"its check. Wall time {result['wall_time_s']:.0f} s.")
    ops = result["operators"]
    header = ["n", "compound", *(f"{op}, zero-shot" for op in ops), "best constituent alone",
              "fine-tuning to target: share of scratch's steps (trials that met it)", "fine-tuned"]
    rows = []
    for n in result["by_size"]:
        for r in (r for r in result["rows"] if r["size"] == n["size"]):
            best = r["best_constituent"]
            ft = r["fine_tune"]
            rows.append([str(r["size"]), r["task"],
                         *("refused" if op in r.get("refused", {}) else _num(r["zero_shot"][op]) for op in ops),
                         f"{best['task']} {_num(best['normalized'])}",
                         f"{ft['fraction']:.1%} ({ft['met']}/{s['trials']})", _num(ft["normalized"])])
        lines = n["lines"]
        rows.append([str(n["size"]), f"mean of {n['compounds']} [min, max]",
                     *(_band(lines[op]) for op in ops), _band(lines["best constituent"]),
                     f"{n['fine_tune_fraction']:.1%}", _band(lines["fine-tuned"])])
    return caption, header, rows


def _kinds_table(result: dict) -> tuple[str, list[str], list[list[str]]]:
    s = result["scale"]
    caption = (f"Compounds by kind at scale {s['name']}: scratch {s['episodes']} x {s['steps']} steps, {s['trials']} "
               f"trials; tests {s['test_episodes']} x {s['test_steps']} steps{_acting(s)} in each compound's test "
               "arena; normalized (x − random) / (scratch − random); measured kind with its shares (agree / opposed / "
               "indifferent or different); H: m1's action entropy (1 = uniform) and its normalized score on each "
               f"constituent's own reward. Wall time {result['wall_time_s']:.0f} s.")
    labels = list(dict.fromkeys(label for r in result["rows"] for label in r["variants"]))
    header = ["compound", "built as", "measured kind", "scratch", "best constituent", *labels, "m1: H, own rewards"]
    rows = []
    for r in result["rows"]:
        m, best = r["measured"], r["best_constituent"]
        m1 = r["variants"].get("m1", {})
        own = " ".join(f"{p} {_num(v)}" for p, v in m1.get("own", {}).items())
        rows.append([f"{r['task']} = {(' ∧ ' if r['kind'] == 'and' else ' ∨ ').join(r['constituents'])}",
                     r["built_as"], f"{m['kind']} ({m['agree']:.2f} / {m['opposed']:.2f} / "
                     f"{m['indifferent'] + m['other']:.2f})", _pm(r["scratch"]),
                     f"{best['task']} {_num(best['normalized'])}",
                     *("refused" if label in r["refused"] else _num(r["variants"][label]["normalized"])
                       if label in r["variants"] else "" for label in labels),
                     f"H {_num(m1.get('entropy'))}; {own}"])
    for title, groups in (("built as", result["by_kind"]), ("measured", result.get("by_measured_kind", {}))):
        for group, g in groups.items():
            rows.append([f"mean, {title} {group}", f"{', '.join(g['compounds'])}", ", ".join(g["measured"]), "1.00",
                         _num(g["best_constituent"]), *(_num(g["normalized"].get(label)) for label in labels),
                         f"H {_num(g['m1_entropy'])}; own {_num(g['m1_own'])}"])
    return caption, header, rows


def _band(b: dict) -> str:
    return "" if b["mean"] is None else f"{b['mean']:.2f} [{b['min']:.2f}, {b['max']:.2f}]"


def markdown(result: dict) -> str:
    """The experiment's table as Markdown."""
    caption, header, rows = table(result)
    lines = [f"| {' | '.join(header)} |", f"|{' --- |' * len(header)}"]
    lines += [f"| {' | '.join(row)} |" for row in rows]
    return caption + "\n\n" + "\n".join(lines) + "\n"


def _fine_tuning(settings: dict) -> str:
    """`` (fine-tuning with 4 robots, lr 0.005)``: what the fine-tunings changed from the skills' own settings."""
    shown = {"robots": "{:g} robots", "learning_rate": "lr {:g}"}
    changes = [shown[k].format(v) for k, v in settings.items() if v is not None]
    own = "the skills' own settings"
    return f" (fine-tuning with {', '.join(changes) or own})"
