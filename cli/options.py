"""Options that several commands share, declared once (in the manner of sqlite-utils): the same flag has the
same name, type and help everywhere."""

from __future__ import annotations

from typing import Annotated

import typer

from lifelong.errors import MAX_SEED

Json = Annotated[bool, typer.Option("--json", help="Print the result as JSON on stdout.")]
Executor = Annotated[str, typer.Option(help="inline | process (local pool) | ray ($RAY_ADDRESS, else a local Ray).")]
Workers = Annotated[int | None, typer.Option(min=1, help="Worker processes (default: one a core).")]
NoWait = Annotated[bool, typer.Option("--no-wait", help="Give up at once (exit 1) on a run that another live "
                                      "coordinator is training, instead of waiting to reuse its result.")]
EvalSeed = Annotated[int, typer.Option(min=0, max=MAX_SEED, help="Seed of the first trial (trial i uses seed + i).")]
Trials = Annotated[int, typer.Option(help="Trials: independent runs from their own random starts.")]
FineTuneRobots = Annotated[int | None, typer.Option("--fine-tune-robots", min=1, help="Robots per update while "
                                                    "fine-tuning (default 4 on the e-puck, where the paper's "
                                                    "training uses 32; another robot's skills keep their own).")]
FineTuneLr = Annotated[float | None, typer.Option("--fine-tune-lr", help="Learning rate while fine-tuning "
                                                  "(default 0.005 on the e-puck, the paper's is 0.01; another "
                                                  "robot's skills keep their own).")]
Actions = Annotated[str, typer.Option("--actions", help="mean | drawn: how skills with continuous actions act "
                                      "(the Burger's): by their Gaussian mean, or drawing mean + std * N(0, 1) as "
                                      "in training. Discrete skills (the e-puck's) always draw. Stored apart.")]
