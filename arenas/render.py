"""Top-view pictures of an arena: the ``rgb_array`` render mode and Fig. 10-style trajectory PNGs."""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from lifelong.arenas.epuck_body import BODY_RADIUS, IR_BEARINGS, IR_RANGE
from lifelong.arenas.robot_files import EPUCK as EPUCK_ROBOT
from lifelong.arenas.spec import LIGHT_RADIUS, ArenaSpec, Box
from PIL import Image, ImageDraw

if TYPE_CHECKING:
    from lifelong.arenas.world import World

PIXELS_PER_METRE = 200
NAVY, BLUE, EPUCK, GREY, LIGHT = (0, 0, 128), (40, 90, 255), (200, 40, 40), (150, 150, 150), (255, 200, 0)


def _canvas(spec: ArenaSpec) -> tuple[Image.Image, ImageDraw.ImageDraw, callable]:
    width, height = spec.size
    img = Image.new("RGB", (round(width * PIXELS_PER_METRE) + 1, round(height * PIXELS_PER_METRE) + 1), "white")
    draw = ImageDraw.Draw(img)

    def px(x: float, y: float) -> tuple[float, float]:
        return x * PIXELS_PER_METRE, (height - y) * PIXELS_PER_METRE  # y up in the world, down in images

    def shape(s, fill) -> None:
        x0, y0, x1, y1 = s.bounds()
        box = [px(x0, y1), px(x1, y0)]
        (draw.rectangle if isinstance(s, Box) else draw.ellipse)(box, fill=fill)

    for region in spec.black_regions:
        shape(region, "black")
    for obstacle in spec.obstacles:
        shape(obstacle, GREY)
    for light in spec.lights or ():
        cx, cy = px(*light.center)
        r = LIGHT_RADIUS * PIXELS_PER_METRE
        draw.ellipse([cx - 2 * r, cy - 2 * r, cx + 2 * r, cy + 2 * r], outline=LIGHT, width=2)
        draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=LIGHT, outline="black")
    draw.rectangle([px(0, height), px(width, 0)], outline=(60, 60, 60), width=3)
    return img, draw, px


def _disc(draw: ImageDraw.ImageDraw, px, x: float, y: float, fill, radius: float = BODY_RADIUS) -> None:
    r = radius * PIXELS_PER_METRE
    cx, cy = px(x, y)
    draw.ellipse([cx - r, cy - r, cx + r, cy + r], fill=fill, outline="black")


def draw_arena(spec: ArenaSpec, trajectory: list[tuple[float, float]] | None = None,
               pose: tuple[float, float, float] | None = None, blue=None,
               ir_raw: np.ndarray | None = None, marks: list[tuple[float, float, float]] | None = None) -> Image.Image:
    """The arena from above, with an optional navy trajectory, the arena's robot at ``pose``, the blue robots
    (``blue``: one (x, y) or several) and ``marks``: red rings at (x, y), sized by their weight."""
    img, draw, px = _canvas(spec)
    body = spec.robot_spec.body.radius
    if marks:
        heaviest = max(w for *_, w in marks)
        for x, y, weight in marks:
            cx, cy = px(x, y)
            r = 4 + 12 * math.sqrt(weight / heaviest)
            draw.ellipse([cx - r, cy - r, cx + r, cy + r], outline=(220, 0, 0), width=3)
    if trajectory and len(trajectory) > 1:
        draw.line([px(x, y) for x, y in trajectory], fill=NAVY, width=2)
        sx, sy = px(*trajectory[0])
        draw.rectangle([sx - 4, sy - 4, sx + 4, sy + 4], outline=NAVY, width=2)
        draw.text((sx + 6, sy - 6), "start", fill=NAVY)
    if blue is not None:
        for bx, by in np.asarray(blue, dtype=np.float64).reshape(-1, 2):
            _disc(draw, px, bx, by, BLUE, body)
    if pose is not None:
        x, y, th = pose
        if ir_raw is not None:
            for bearing, raw in zip(IR_BEARINGS, ir_raw):
                a = th + bearing
                sx, sy = x + BODY_RADIUS * math.cos(a), y + BODY_RADIUS * math.sin(a)
                ex, ey = sx + IR_RANGE * math.cos(a), sy + IR_RANGE * math.sin(a)
                draw.line([px(sx, sy), px(ex, ey)], fill=(255, 160, 0) if raw > 500 else (120, 200, 120), width=1)
        _disc(draw, px, x, y, EPUCK, body)
        draw.line([px(x, y), px(x + body * math.cos(th), y + body * math.sin(th))],
                  fill="white", width=2)
    return img


def render_top_view(world: World, robot: int = 0, show_rays: bool = False) -> np.ndarray:
    """An (H, W, 3) uint8 top view of one robot's copy of the world."""
    ir = show_rays and world.robot.name == EPUCK_ROBOT  # the e-puck's IR rays; other robots' sensors are not drawn
    readings = world.readings(np.full(world.num_robots, -1), np.zeros(world.num_robots)) if ir else None
    img = draw_arena(world.spec, world.trajectories[robot] if world.trajectories else None,
                     tuple(world.poses[robot]), world.blue[robot] if world.has_blue else None,
                     readings.ir_raw[robot] if readings is not None else None)
    return np.asarray(img)


def captioned(img: Image.Image, lines: list[str]) -> Image.Image:
    """``img`` under a white band holding ``lines`` of text (what the picture shows)."""
    if not lines:
        return img
    height = 14 * len(lines) + 10
    out = Image.new("RGB", (img.width, img.height + height), "white")
    out.paste(img, (0, height))
    draw = ImageDraw.Draw(out)
    for i, line in enumerate(lines):
        draw.text((6, 5 + 14 * i), line, fill="black")
    return out


def save_png(spec: ArenaSpec, path: str | Path, trajectory: list[tuple[float, float]] | None = None,
             pose: tuple[float, float, float] | None = None, blue=None,
             caption: list[str] | None = None, marks: list[tuple[float, float, float]] | None = None) -> Path:
    """Write the arena (and a trajectory, like Fig. 10, under ``caption``'s lines) to ``path`` as PNG."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    captioned(draw_arena(spec, trajectory, pose, blue, marks=marks), caption or []).save(path)
    return path
