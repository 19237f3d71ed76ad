"""Inline SVG for the site's pages: line charts of training curves and the lineage graph of skills.

Written by hand rather than by matplotlib: a library of 1,000 skills has 1,000 curves to draw, and a page
must open from disk with nothing else loaded. Every mark carries a ``<title>`` (the browser's tooltip) so a
value can be read without JavaScript.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from html import escape

PALETTE = ("#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22",
           "#17becf")


@dataclass(frozen=True)
class Series:
    """One line of a chart: y against x = 1, 2, ... (episodes)."""

    label: str
    values: Sequence[float]
    href: str | None = None
    """Where the legend entry links to (the skill's page)."""


def _ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    """Round tick values spanning [lo, hi]."""
    if hi <= lo:
        return [lo]
    raw = (hi - lo) / count
    magnitude = 10 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1, 2, 2.5, 5, 10) if m * magnitude >= raw)
    first = math.ceil(lo / step) * step
    return [first + i * step for i in range(int((hi - first) / step + 1e-9) + 1)]


def _number(value: float) -> str:
    return f"{value:,.0f}" if abs(value) >= 100 or value == int(value) else f"{value:.2g}"


MARKED = 30
"""A series of at most this many points is drawn with a dot at each."""


def line_chart(series: Sequence[Series], x_label: str, y_label: str, width: int = 640, height: int = 300,
               legend_limit: int = 12) -> str:
    """The series as polylines on shared axes, with a legend of at most ``legend_limit`` entries (the rest are
    still drawn, and named by their tooltips)."""
    drawn = [s for s in series if len(s.values) > 0]
    if not drawn:
        return '<p class="empty">no training curve to draw</p>'
    left, right, top, bottom = 64, 16, 12, 44
    legend_rows = min(len(drawn), legend_limit)
    total_height = height + 16 * ((legend_rows + 2) // 3)
    plot_w, plot_h = width - left - right, height - top - bottom
    finite = [v for s in drawn for v in s.values if math.isfinite(v)]
    lo, hi = (min(finite), max(finite)) if finite else (0.0, 1.0)
    if hi == lo:
        lo, hi = lo - 1, hi + 1
    longest = max(len(s.values) for s in drawn)

    def x(i: int) -> float:
        return left + (plot_w * (i / (longest - 1)) if longest > 1 else plot_w / 2)

    def y(v: float) -> float:
        return top + plot_h * (1 - (v - lo) / (hi - lo))

    parts = [f'<svg class="chart" xmlns="http://www.w3.org/2000/svg" width="{width}" height="{total_height}" '
             f'viewBox="0 0 {width} {total_height}" role="img" aria-label="{escape(y_label)} against '
             f'{escape(x_label)}">',
             f'<rect x="{left}" y="{top}" width="{plot_w}" height="{plot_h}" class="frame"/>']
    for t in _ticks(lo, hi):
        parts.append(f'<line x1="{left}" x2="{left + plot_w}" y1="{y(t):.1f}" y2="{y(t):.1f}" class="grid"/>'
                     f'<text x="{left - 6}" y="{y(t) + 4:.1f}" class="tick" text-anchor="end">{_number(t)}</text>')
    for t in _ticks(1, longest):
        if t == int(t) and 1 <= t <= longest:
            parts.append(f'<text x="{x(int(t) - 1):.1f}" y="{top + plot_h + 16}" class="tick" '
                         f'text-anchor="middle">{int(t)}</text>')
    parts.append(f'<text x="{left + plot_w / 2}" y="{top + plot_h + 34}" class="axis" text-anchor="middle">'
                 f'{escape(x_label)}</text>'
                 f'<text x="14" y="{top + plot_h / 2}" class="axis" text-anchor="middle" '
                 f'transform="rotate(-90 14 {top + plot_h / 2})">{escape(y_label)}</text>')
    for i, s in enumerate(drawn):
        color = PALETTE[i % len(PALETTE)]
        points = " ".join(f"{x(j):.1f},{y(v):.1f}" for j, v in enumerate(s.values) if math.isfinite(v))
        last = s.values[-1]
        tip = f"<title>{escape(s.label)}: last {last:.4g}, best {max(s.values):.4g} over {len(s.values)} points</title>"
        parts.append(f'<polyline class="series" points="{points}" stroke="{color}">{tip}</polyline>')
        if len(s.values) <= MARKED:  # a short curve (a fine-tuning of one episode) shows its points
            parts.extend(f'<circle cx="{x(j):.1f}" cy="{y(v):.1f}" r="2.5" fill="{color}"/>'
                         for j, v in enumerate(s.values) if math.isfinite(v))
    for i, s in enumerate(drawn[:legend_limit]):
        color = PALETTE[i % len(PALETTE)]
        lx, ly = left + (i % 3) * (plot_w / 3), height + 4 + 16 * (i // 3)
        label = escape(s.label)
        text = f'<text x="{lx + 18:.1f}" y="{ly + 4}" class="legend">{label}</text>'
        if s.href:
            text = f'<a href="{escape(s.href)}">{text}</a>'
        parts.append(f'<line x1="{lx:.1f}" x2="{lx + 14:.1f}" y1="{ly}" y2="{ly}" stroke="{color}" '
                     f'stroke-width="3"/>{text}')
    if len(drawn) > legend_limit:
        parts.append(f'<text x="{left}" y="{total_height - 2}" class="legend">and {len(drawn) - legend_limit} more '
                     "(their tooltips name them)</text>")
    parts.append("</svg>")
    return "".join(parts)


@dataclass(frozen=True)
class Node:
    """A skill in a lineage graph."""

    id: int
    label: str
    detail: str
    href: str
    highlight: bool = False
    """A skill of the page's own task (the others are its ancestors from other tasks)."""


@dataclass(frozen=True)
class Edge:
    """A stored parent link: ``child`` was made from ``parent`` in the role ``role`` (constituent, start)."""

    child: int
    parent: int
    role: str


WRAP = 8
"""Nodes a row of the lineage graph holds; a generation with more wraps onto further rows."""


def lineage_graph(nodes: Sequence[Node], edges: Sequence[Edge]) -> str:
    """Parents above children, a layer per generation (a skill one below its deepest parent), an arrow per
    stored parent link, labelled by its role."""
    if not nodes:
        return '<p class="empty">no skills yet</p>'
    parents: dict[int, list[int]] = {n.id: [] for n in nodes}
    for e in edges:
        parents[e.child].append(e.parent)
    depth: dict[int, int] = {}
    for n in sorted(nodes, key=lambda n: n.id):  # a parent is stored before its child: a smaller id
        depth[n.id] = 1 + max((depth.get(p, 0) for p in parents[n.id]), default=-1)
    rows: dict[int, list[Node]] = {}
    for n in sorted(nodes, key=lambda n: n.id):
        rows.setdefault(depth[n.id], []).append(n)
    layers = [row[i:i + WRAP] for _, row in sorted(rows.items()) for i in range(0, len(row), WRAP)]
    box_w, box_h, gap_x, gap_y = 150, 40, 24, 56
    widest = max(len(row) for row in layers)
    width = max(widest * (box_w + gap_x) + gap_x, 320)
    height = len(layers) * (box_h + gap_y) + gap_y // 2
    where: dict[int, tuple[float, float]] = {}
    for d, row in enumerate(layers):
        offset = (width - len(row) * (box_w + gap_x) + gap_x) / 2
        for i, n in enumerate(row):
            where[n.id] = (offset + i * (box_w + gap_x), gap_y / 2 + d * (box_h + gap_y))
    parts = [f'<svg class="lineage" xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" '
             f'viewBox="0 0 {width} {height}" role="img" aria-label="lineage of {len(nodes)} skills">',
             '<defs><marker id="arrow" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" markerHeight="7" '
             'orient="auto-start-reverse"><path d="M 0 0 L 10 5 L 0 10 z" class="arrowhead"/></marker></defs>']
    for e in edges:
        (px, py), (cx, cy) = where[e.parent], where[e.child]
        x1, y1, x2, y2 = px + box_w / 2, py + box_h, cx + box_w / 2, cy
        parts.append(f'<g class="edge" data-parent="{e.parent}" data-child="{e.child}" data-role="{escape(e.role)}">'
                     f'<line x1="{x1:.1f}" y1="{y1:.1f}" x2="{x2:.1f}" y2="{y2:.1f}" marker-end="url(#arrow)"/>'
                     f'<text x="{(x1 + x2) / 2 + 4:.1f}" y="{(y1 + y2) / 2:.1f}" class="role">{escape(e.role)}</text>'
                     f"<title>skill {e.child} from skill {e.parent} ({escape(e.role)})</title></g>")
    for n in nodes:
        x, y = where[n.id]
        parts.append(f'<a href="{escape(n.href)}"><g class="node{" own" if n.highlight else ""}" '
                     f'data-skill="{n.id}"><rect x="{x:.1f}" y="{y:.1f}" width="{box_w}" height="{box_h}" rx="6"/>'
                     f'<text x="{x + box_w / 2:.1f}" y="{y + 16:.1f}" text-anchor="middle" class="label">'
                     f'{escape(n.label)}</text><text x="{x + box_w / 2:.1f}" y="{y + 31:.1f}" text-anchor="middle" '
                     f'class="detail">{escape(n.detail)}</text><title>{escape(n.label)}: {escape(n.detail)}</title>'
                     "</g></a>")
    parts.append("</svg>")
    return "".join(parts)
