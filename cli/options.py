"""Options that several commands share, declared once (in the manner of sqlite-utils): the same flag has the
same name, type and help everywhere."""

from __future__ import annotations

from pathlib import Path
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
Robot = Annotated[str | None, typer.Option("--robot", help="The robot, by name: e-puck (the default), "
                                           "turtlebot3-burger, or one a plugin registers. Its profile says what it "
                                           "trains with and which tasks its experiments run; another robot's runs "
                                           "are stored apart (tags quick-turtlebot3-burger/...).")]
Learner = Annotated[str | None, typer.Option("--learner", help="a2c | ppo | a learner a plugin registered "
                                             "(lifelong.register_learner). Default: the robot's profile's (a2c on "
                                             "the e-puck, ppo on the Burger); another learner's runs are stored "
                                             "apart (tags quick-ppo/...).")]
Scale = Annotated[str, typer.Option(help="quick | paper (50 x 20,000 steps, 10 trials), or a plugin's scale.")]
Markdown = Annotated[Path | None, typer.Option(help="Also write the table as Markdown here.")]
Figures = Annotated[Path, typer.Option(help="Where the PNG figures go.")]
Gamma = Annotated[float | None, typer.Option(help="Discount for every run, instead of the scale's (0.9); runs are "
                                             "stored apart.")]
ScaleTrials = Annotated[int | None, typer.Option("--trials", help="Run only the scale's first N trials (default: "
                                                 "all, 5 quick, 10 paper), or more. Trial i is the same run whatever "
                                                 "N, so a later run with more trials reuses these.")]
FirstSeed = Annotated[int, typer.Option("--first-seed", min=0, max=MAX_SEED, help="Trial i trains from seed "
                                        "FIRST+i and is tested from 50,000+FIRST+i, another realization; runs are "
                                        "stored apart (tags paper-from10/...).")]
Increment = Annotated[int | None, typer.Option("--increment", help="Solve's training increment in steps (default: "
                                               "one episode of the scale, 5,000 quick, 20,000 paper); another one's "
                                               "runs are stored apart.")]
Html = Annotated[Path | None, typer.Option("--html", help="Also write the experiment's page, with its table and "
                                           "figures, to this folder (index.html).")]
