"""``lifelong`` commands. Each parses, calls one public API function and renders the result."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import typer
from rich.console import Console
from rich.table import Table

import lifelong
from arenas import EPuckVectorEnv, builtin_arena_names, load_arena, save_png

app = typer.Typer(help="Lifelong-learning e-puck agents with a knowledge base of composable skills.",
                  no_args_is_help=True, add_completion=False)
bench_app = typer.Typer(help="Throughput benchmarks (ratios measured in the same run).", no_args_is_help=True)
app.add_typer(bench_app, name="bench")
err = Console(stderr=True)
out = Console()


@app.command()
def demo(out_dir: Path = typer.Option(Path("out/demo"), help="Where the PNG figures go.")) -> None:
    """Render the seven arenas with a random robot's trajectory and print steps/s.

    Example: lifelong demo --out-dir out/demo
    """
    table = Table(title="Random robot in each arena")
    for col in ("arena", "robots", "steps/s", "figure"):
        table.add_column(col)
    rng = np.random.default_rng(0)
    for name in builtin_arena_names():
        env = EPuckVectorEnv(16, name)
        env.world.trajectories = [[] for _ in range(16)]
        env.reset(seed=0)
        start = time.perf_counter()
        for _ in range(1000):
            env.step(rng.choice(3, 16, p=[0.15, 0.7, 0.15]))
        rate = 16 * 1000 / (time.perf_counter() - start)
        path = save_png(load_arena(name), out_dir / f"{name}.png", env.world.trajectories[0])
        table.add_row(name, "16", f"{rate:,.0f}", str(path))
    out.print(table)


@bench_app.command("env")
def bench_env(steps: int = typer.Option(2000, min=100, help="Steps per timing round."),
              as_json: bool = typer.Option(False, "--json", help="Print one JSON object.")) -> None:
    """Simulator speed: pymunk floor, single env, batched env at 1/16/64/128 robots.

    Example: lifelong bench env --json
    """
    result = lifelong.bench_env(steps)
    if as_json:
        print(json.dumps(result))
        return
    out.print(f"floor (pymunk step + 8 ray queries): {result['floor_us_per_step']:.1f} us/step")
    out.print(f"single gymnasium env: {result['single_us_per_step']:.1f} us/step "
              f"({result['single_over_floor']:.2f}x the floor)")
    for n, rate in result["batched"].items():
        out.print(f"batched, {n:>3} robots: {rate:>10,.0f} robot-steps/s "
                  f"({result['batched_over_single'][n]:.1f}x the single env)")


if __name__ == "__main__":
    app()
