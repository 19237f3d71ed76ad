"""``lifelong`` commands. Each parses, calls the public Python API and renders; data to stdout, messages to
stderr, exit code 2 for bad input and 1 for runtime failures."""

from __future__ import annotations

import atexit
import json
import os
import re
import shlex
import signal
import sys
import threading
import time
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from functools import partial, wraps
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import typer
from lifelong.cli.options import (
    Actions,
    EvalSeed,
    Executor,
    Figures,
    FineTuneLr,
    FineTuneRobots,
    FirstSeed,
    Gamma,
    Html,
    Increment,
    Json,
    Learner,
    Markdown,
    NoWait,
    Robot,
    Scale,
    ScaleTrials,
    Trials,
    Workers,
)
from rich.console import Console
from rich.table import Table
from rich.tree import Tree

import lifelong
from lifelong.errors import MAX_SEED, TRACEBACK_ENVIRONMENT, InputError, Interrupted, LifelongError, plural, raised
from lifelong.rooms.stop import STOP_REQUESTED, STOPS_ITSELF

if TYPE_CHECKING:
    from lifelong.rooms.views import TaskView

def _flags_take_no_value() -> None:
    """Typer 0.29 prints a ``<bool>`` type beside every flag (``--json <bool>``, even ``--help <bool>``), and users
    then type ``--json true``. A flag takes no value, so its help shows none."""
    from typer.core import TyperOption

    shown = getattr(TyperOption, "display_type_rich", None)
    if shown is None or getattr(shown, "_flags_fixed", False):
        return  # a typer that renders flags another way

    def display_type_rich(self, ctx):
        return None if getattr(self, "is_flag", False) else shown(self, ctx)

    display_type_rich._flags_fixed = True
    TyperOption.display_type_rich = display_type_rich


_flags_take_no_value()

app = typer.Typer(help="Lifelong-learning e-puck agents with a knowledge base of composable skills.",
                  no_args_is_help=True, add_completion=False, pretty_exceptions_enable=False)
bench_app = typer.Typer(help="Throughput benchmarks (ratios measured in the same run).", no_args_is_help=True)
app.add_typer(bench_app, name="bench")
plot_app = typer.Typer(help="Figures: reward curves and trajectories (PNG).", no_args_is_help=True)
app.add_typer(plot_app, name="plot")
experiment_app = typer.Typer(help="The experiments: table2 and table3 (the paper's Tables II and III), finetune "
                             "(the cost of fine-tuning), stream (a lifelong task stream), limit (the composition "
                             "limit) and kinds (compounds of every kind). Finished runs in the "
                             "knowledge base are reused, so an interrupted experiment resumes. Runs are stored in "
                             "out/experiments.db unless --db (or LIFELONG_DB) names another knowledge base, so that "
                             "yours stays yours.", no_args_is_help=True)
app.add_typer(experiment_app, name="experiment")
results_app = typer.Typer(help="Results kept as data (docs/results/*.json): record, check against a rerun, render "
                          "docs/results.md's tables.", no_args_is_help=True)
app.add_typer(results_app, name="results")
_no_color = bool(os.environ.get("NO_COLOR"))
def _console(stderr: bool = False) -> Console:
    """Messages print as one line each (soft wrap), and on a pipe or in a file, where rich would assume 80
    columns, tables get room to stay whole instead of wrapping and truncating their cells. Messages on stderr
    are plain text: rich markup would eat their brackets (``pip install 'lifelong[ray]'``, a user's path)."""
    console = Console(stderr=stderr, no_color=_no_color, highlight=False, soft_wrap=True, markup=not stderr)
    if not console.is_terminal and "COLUMNS" not in os.environ:
        console.width = 240
    return console


out = _console()
err = _console(stderr=True)
_state: dict[str, str | None] = {"db": None}
EXPERIMENTS_DB = "out/experiments.db"
"""Experiments store hundreds of skills: without --db (or LIFELONG_DB) they get a knowledge base of their own,
so that the user's library (./skills.db) and its report stay theirs."""


def _print_version(value: bool) -> None:
    if value:
        out.print(f"lifelong {lifelong.__version__}")
        raise typer.Exit()


@app.callback()
def main(ctx: typer.Context,
         db: str | None = typer.Option(None, "--db", envvar="LIFELONG_DB",
                                       help="Knowledge base: a SQLite path or SQLAlchemy URL (default ./skills.db)."),
         plugin: list[str] = typer.Option([], "--plugin", help="A module to import first, which registers rewards "
                                          "(repeat; also $LIFELONG_PLUGINS, comma-separated)."),
         version: bool = typer.Option(False, "--version", is_eager=True, callback=_print_version,
                                      help="Print the version and exit.")) -> None:
    """Train primitive skills once, keep them, compose them for compound tasks."""
    if ctx.invoked_subcommand is not None:
        try:
            lifelong.load_plugins(lifelong.plugin_names(plugin))
        except InputError as exc:
            err.print(f"error: {exc}")
            raise typer.Exit(2) from None
    if not os.environ.get(TRACEBACK_ENVIRONMENT):
        warnings.showwarning = _show_warning
    if threading.current_thread() is threading.main_thread():  # signal handlers can only be set there
        STOP_REQUESTED.clear()
        signal.signal(signal.SIGTERM, _terminated)
        signal.signal(signal.SIGINT, _interrupt)
        atexit.unregister(_ignore_stop_signals)  # once, however many commands run in this process
        atexit.register(_ignore_stop_signals)
    _state["db"] = db
    if ctx.invoked_subcommand == "compose":
        _describe_operators(ctx.command.get_command(ctx, "compose"))


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning is one line on stderr, ``warning: ...``, not Python's file, line number and source line."""
    err.print(f"warning: {message}")


_stopped_by = [signal.SIGINT]
"""The signal that stopped the command: its exit code is 128 + its number (130 for Ctrl-C, 143 for SIGTERM)."""


def _terminated(*_) -> None:
    """SIGTERM (what a job scheduler sends before it preempts) stops a command the way Ctrl-C does, so that
    training checkpoints every run; the command then exits 143, as the convention for SIGTERM is."""
    _stopped_by[0] = signal.SIGTERM
    _interrupt()


def _interrupt(*_) -> None:
    """Ctrl-C (and SIGTERM): raise KeyboardInterrupt, and set the stop flag that inline training checks at every
    update, in case Python swallows the exception (it does when one is raised while a ``__del__`` runs).

    Only the first: a second Ctrl-C while the first is writing checkpoints, or while Python runs its exit
    handlers, raised in the middle of them (a checkpoint named but not written, "Exception ignored in atexit
    callback" and a traceback). It says that the command is stopping; ``kill -9`` stops it at once."""
    if not STOP_REQUESTED.request():  # atomic: this handler may itself have interrupted the first one
        os.write(2, b"still stopping: writing checkpoints (kill -9 stops at once, without them)\n")
        return
    if not STOPS_ITSELF.is_set():  # inline training stops at its next update, with no exception mid-lock
        raise KeyboardInterrupt


def _interrupted_exit() -> int:
    return 128 + int(_stopped_by[0])


def _ignore_stop_signals() -> None:
    """At exit, after the other exit handlers, once a stop was asked for: ignore SIGINT and SIGTERM. Python puts
    back their default action while it shuts down, and a second Ctrl-C then killed the process (exit -2, not
    130)."""
    if STOP_REQUESTED.is_set():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _describe_operators(command) -> None:
    """Fill ``compose --method``'s help from the operator registry. Done here, as compose starts (and before
    its --help is printed), because the registry imports torch, which ``lifelong --help`` should not wait for."""
    method = next(p for p in command.params if p.name == "method")
    method.help = "; ".join(f"{op.name}: {op.description}" for op in lifelong.OPERATORS.values()) + "."


_opened: list[lifelong.Library] = []
_created: list[Path] = []
"""SQLite files that the command's libraries made: a refusal removes them, so it leaves no new file behind."""


def _new_sqlite_file(db: str | None) -> Path | None:
    """The file ``db`` names, if it is a SQLite path (or the default) with no file there yet."""
    from lifelong.skills_db import DEFAULT_PATH, database_url

    target = str(db or os.environ.get("LIFELONG_DB") or DEFAULT_PATH)
    if "://" in target:
        url = database_url(target)
        if not url.startswith("sqlite:///") or url in ("sqlite:///", "sqlite:///:memory:"):
            return None
        target = url.removeprefix("sqlite:///")
    path = Path(target).expanduser()
    return None if path.exists() else path


def _library(db: str | None = None, read_only: bool = False) -> lifelong.Library:
    """The command's library (``--db``, or ``db``); its connections close when the command ends. ``read_only``
    (a command that only reads): where no SQLite file exists yet, an empty library in memory, so that reading
    it makes no file."""
    db = db or _state["db"]
    new = _new_sqlite_file(db)
    if read_only and new is not None and new.parent.is_dir():  # (a path that cannot be one is refused as such)
        db, new = "sqlite://", None
    lib = lifelong.Library(db)
    if new is not None:
        _created.append(new)
    _opened.append(lib)
    return lib


def _close_libraries() -> None:
    """Close every connection a command opened (SQLite checkpoints its WAL then), as a process exit would:
    in-process callers (tests, notebooks) see the database as a finished command leaves it."""
    while _opened:
        _opened.pop().close()


def _remove_created() -> None:
    """After a refusal: the SQLite files the command made (their schema only, since a refusal stores nothing)
    go, with their WAL and shared-memory files."""
    _close_libraries()
    while _created:
        made = _created.pop()
        for leftover in (made, *(made.with_name(made.name + x) for x in ("-wal", "-shm"))):
            leftover.unlink(missing_ok=True)


def _unexpected(exc: Exception) -> NoReturn:
    """User code raised (a plugin's reward or sensor), or a bug: a runtime failure in one line, not a
    traceback, unless ``$LIFELONG_TRACEBACK`` asks for it."""
    if os.environ.get(TRACEBACK_ENVIRONMENT):
        raise exc
    err.print(f"failed: {raised(exc)} (set {TRACEBACK_ENVIRONMENT}=1 to see the traceback)")
    raise typer.Exit(1) from None


def handled(fn: Callable) -> Callable:
    """Map library errors to messages and exit codes at the edge."""

    @wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except InputError as exc:
            _remove_created()
            err.print(f"error: {exc}")
            raise typer.Exit(2) from None
        except Interrupted as exc:  # a stop that training turned into its own error (solve, compose, demo): still
            err.print(f"interrupted: {exc}")  # the signal's exit code, as for a KeyboardInterrupt
            raise typer.Exit(_interrupted_exit()) from None
        except LifelongError as exc:
            err.print(f"failed: {exc}")
            raise typer.Exit(1) from None
        except ValueError as exc:
            arena_errors = sys.modules.get("lifelong.arenas.errors")  # loaded by then if an arena or sensor raised it
            if arena_errors is None or not isinstance(exc, arena_errors.ArenaError):
                _unexpected(exc)
            _remove_created()
            err.print(f"error: {exc}")
            raise typer.Exit(2) from None
        except KeyboardInterrupt:
            err.print("interrupted")
            raise typer.Exit(_interrupted_exit()) from None
        except OSError as exc:  # the system refused something (disk full, too many open files): a runtime failure
            err.print(f"failed: {exc}")
            raise typer.Exit(1) from None
        except (typer.Exit, typer.Abort, typer.TyperException):  # the command's own exit, or typer's usage errors
            raise
        except Exception as exc:
            _unexpected(exc)
        finally:
            _close_libraries()
            _created.clear()

    return wrapper


def _fine_tuning(robots: int | None, learning_rate: float | None) -> lifelong.FineTuning | None:
    """The e-puck's default fine-tuning (``lifelong.FEW_ROBOTS``) with the options given replacing its fields;
    None, the skill's robot's default, when none is given."""
    if robots is None and learning_rate is None:
        return None
    default = lifelong.FEW_ROBOTS
    return lifelong.FineTuning(default.robots if robots is None else robots,
                               default.learning_rate if learning_rate is None else learning_rate)


def _budget(episodes: int, steps: int) -> lifelong.Budget:
    return lifelong.Budget(episodes, steps)


@app.command("add-task")
@handled
def add_task(name: str = typer.Argument(..., help="Task name."),
             and_: list[str] = typer.Option([], "--and", help="A constituent (repeat for an AND task)."),
             or_: list[str] = typer.Option([], "--or", help="An alternative (repeat for an OR task: its reward "
                                           "is the constituents' max)."),
             reward: str | None = typer.Option(None, help="module:function of a registered reward (primitive)."),
             features: list[str] = typer.Option([], "--features", help="Task-specific features (repeat)."),
             arena: str | None = typer.Option(None, help="Scaffolded arena: a built-in name or a .toml path."),
             description: str = typer.Option("", help="What the task is."),
             from_file: Path | None = typer.Option(None, "--from-file", help="A task .toml (see docs/cli.md)."),
             test_arena: str | None = typer.Option(None, "--test-arena", help="Where the task is tested: a built-in "
                                                   "name or a .toml path (default: its robot's profile's; the "
                                                   "e-puck's Test_Arena_4)."),
             and_reward: str = typer.Option("mean", "--and-reward", help="An AND's reward per step: mean of its "
                                            "constituents' (the paper's) or min (no partial credit: what its "
                                            "worst-done constituent earns).")
             ) -> None:
    """Register a task: a primitive (--reward --features --arena), an AND (--and p1 --and p3), an OR (--or p1
    --or p3), or a file.

    Example: lifelong add-task C5 --and p1 --and p2 --arena Test_Arena_3 ; lifelong add-task C1-min --and p1
    --and p3 --and-reward min
    """
    spec = _library().define_task(name, and_, reward, features, arena, description, from_file, test_arena, or_,
                                  and_reward)
    err.print(f"added {spec.connective if spec.compound else spec.kind} task {spec.name}")


@app.command()
@handled
def train(task: str = typer.Argument(..., help="Task name."),
          representation: int = typer.Option(1, help="1: shared state (the paper's 12 features, plus those of "
                                             "any other sensor the task reads); 2: task-specific."),
          episodes: int = typer.Option(20, help="Episodes."), steps: int = typer.Option(5000, help="Steps/episode."),
          seed: int = typer.Option(0, min=0, max=MAX_SEED, help="Seed of the first trial."),
          trials: int = typer.Option(1, help="Independent runs (seeds seed, seed+1, ...)."),
          arena: str | None = typer.Option(None, help="Train here instead (built-in name or .toml path)."),
          non_scaffolded: bool = typer.Option(False, "--non-scaffolded", help="Train in the task's test arena."),
          learner: Learner = None,
          hidden: list[int] = typer.Option([], "--hidden", help="Units of a hidden layer (repeat for several: "
                                           "--hidden 64 --hidden 64; default one layer of 32, the paper's, on "
                                           "the e-puck, two of 64 on another robot)."),
          n_steps: int | None = typer.Option(None, "--n-steps", help="Steps per robot between updates (default "
                                             "the learner's: A2C 8, which suits the quick 100k steps, 32 suiting "
                                             "1M; PPO 64 per rollout)."),
          gamma: float | None = typer.Option(None, "--gamma", help="Discount (default 0.9; docs/tasks.md)."),
          weight_init: str | None = typer.Option(None, "--weight-init", help="How the first networks are drawn: "
                                                 "torch (nn.Linear's default; the default) | orthogonal "
                                                 "(Stable-Baselines3's: orthogonal weights, the actor's output "
                                                 "scaled by 0.01, zero biases)."),
          grad_clip: str | None = typer.Option(None, "--grad-clip", help="per-network (actor and critic each "
                                               "clipped to max_grad_norm; the default) | joint (both by one "
                                               "factor, from their norm together: Stable-Baselines3's)."),
          executor: Executor = "process",
          workers: Workers = None,
          log_dir: Path | None = typer.Option(None, "--log-dir", help="Write training logs here, a folder per run: "
                                              "CSV, and TensorBoard events with the 'tensorboard' extra."),
          reuse: bool = typer.Option(False, "--reuse", help="Return the stored skill of a seed already trained "
                                     "with exactly these settings instead of training it again."),
          no_wait: NoWait = False) -> None:
    """Train skills for a task from scratch and store them (a compound too: that is learning it from scratch).

    A progress bar follows each run. Ctrl-C, or SIGINT/SIGTERM to the process, leaves a checkpoint per
    unfinished run beside the knowledge base (skills.db.checkpoints/); the same command resumes them. A seed
    already trained with the same settings is trained again and stored as another skill, unless --reuse.

    Example: lifelong train p1 --episodes 20 --steps 5000 --trials 2 --log-dir out/logs
    """
    from lifelong.agents.logger import tensorboard_available

    if log_dir is not None and not tensorboard_available():
        err.print("note: tensorboard is not installed, so the logs are CSV only (pip install 'lifelong[tensorboard]')")
    start = time.perf_counter()
    budget = _budget(episodes, steps)
    lib = _library()
    lib.trainer.wait = not no_wait
    from lifelong.agents.learners import robot_defaults

    layers = (hidden[0] if len(hidden) == 1 else tuple(hidden)) if hidden else None
    config = robot_defaults(lib.task(task).robot, learner, n_steps=n_steps, gamma=gamma, weight_init=weight_init,
                            grad_clip=grad_clip, hidden=layers)
    plan = lib.trainer.plan(task, representation, budget, seed, not non_scaffolded, config, trials, arena,
                            lib.checkpoint_dir)
    returned = plan.reused(reuse)
    seeds = [seed + i for i in range(trials) if i not in returned]
    again = [k for i, k in enumerate(plan.same) if k is not None and i not in returned]
    if again:
        err.print(f"note: skill(s) {', '.join(map(str, again))} already hold runs with these settings; "
                  "this stores new ones (--reuse returns those instead)")
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=err, transient=True) as progress:
        bars = [progress.add_task(f"{task} seed {s}", total=episodes) for s in seeds]

        def on_episode(episode: int, total: int, reward: float) -> None:
            progress.update(bars[0], completed=episode, description=f"{task} seed {seeds[0]} (last {reward:.0f})")

        finished: list[int] = []

        def on_job(index: int, outcome) -> None:
            progress.update(bars[index], completed=episodes)
            finished.append(index)

        try:
            with heartbeat(f"train {task}", lib, runs_left(finished, len(seeds))):
                ids = lib.train(task, representation, budget, seed, not non_scaffolded, trials=trials, config=config,
                                executor=executor, workers=workers, checkpoint_dir=lib.checkpoint_dir,
                                arena=arena, log_dir=log_dir, on_job=on_job,
                                on_episode=on_episode if executor == "inline" else None, reuse=reuse)
        except (KeyboardInterrupt, Interrupted) as exc:
            progress.stop()
            left = sorted(lib.checkpoint_dir.glob("*.safetensors")) if lib.checkpoint_dir.is_dir() else []
            where = (f"{plural(len(left), 'checkpoint')} in {lib.checkpoint_dir}" if left
                     else "runs on Ray do not checkpoint: the same command trains the unfinished ones from their "
                          "first episode" if executor == "ray" else "no checkpoint was written")
            done = f"{str(exc).removeprefix('training interrupted; ')}; " if isinstance(exc, Interrupted) else ""
            # the same command resumes exactly: the runs that finished are recorded beside the checkpoints, and
            # the rerun returns them instead of training them again
            # from this folder: a relative --db (or the default ./skills.db) elsewhere is another knowledge base
            err.print(f"interrupted: {done}{where}; resume with the same command, in {shlex.quote(os.getcwd())}:"
                      "\n  lifelong " + " ".join(map(shlex.quote, sys.argv[1:])))
            raise typer.Exit(_interrupted_exit()) from None
    resumed = len([i for i in plan.checkpointed if i not in returned])
    took = (f"trained {plural(len(seeds), 'run')}" + (f" ({resumed} resumed from checkpoints)" if resumed else "")
            + (f", returned {len(returned)} already stored" if returned else ""))
    err.print(f"{task}: {took}; skill(s) {', '.join(map(str, ids))} in {time.perf_counter() - start:.1f}s"
              + (f"; logs in {log_dir}" if log_dir is not None else ""))
    print(json.dumps({"task": task, "skills": ids}))


@app.command()
@handled
def compose(task: str = typer.Argument(..., help="A compound task (an AND or an OR)."),
            method: str = typer.Option("1", help="A composition operator (the list is filled in as compose starts)."),
            weights: list[float] = typer.Option([], "--weights", help="One coefficient per constituent (method 1: "
                                                 "the composed parameters are Σ c_i θ_i; default 1/n each)."),
            train_missing: bool = typer.Option(False, "--train-missing", help="Train absent constituents first."),
            fine_tune: int | None = typer.Option(None, "--fine-tune", min=1,
                                                 help="Fine-tune for this many episodes (default: not at all)."),
            fine_tune_robots: FineTuneRobots = None,
            fine_tune_lr: FineTuneLr = None,
            episodes: int = typer.Option(20, help="Episodes for missing constituents."),
            steps: int = typer.Option(5000, help="Steps per episode (training and fine-tuning)."),
            seed: int = typer.Option(0, min=0, max=MAX_SEED,
                                     help="Seed of the missing constituents' training and of fine-tuning."),
            skill: list[str] = typer.Option([], "--skill", help="CONSTITUENT=SKILL: compose from this skill (an "
                                            "id or run tag) of that constituent instead of its newest (repeat)."),
            no_wait: NoWait = False) -> None:
    """Compose a compound task's skill from its constituents' skills (each one's newest, or those --skill names).

    Example: lifelong compose C1 --method 1 --train-missing --fine-tune 2 ; lifelong compose C1 --skill p1=7
    """
    chosen = {}
    for item in skill:
        name, sep, ref = item.partition("=")
        if not sep or not name or not ref:
            raise InputError(f"--skill takes CONSTITUENT=SKILL (e.g. --skill p1=7), got {item!r}")
        chosen[name] = ref
    if fine_tune is None and (fine_tune_robots is not None or fine_tune_lr is not None):
        raise InputError("--fine-tune-robots and --fine-tune-lr change a fine-tuning: give --fine-tune EPISODES too")
    settings = _fine_tuning(fine_tune_robots, fine_tune_lr)
    lib = _library()
    lib.trainer.wait = not no_wait
    operator = lifelong.OPERATORS.get(method)
    missing = ([m for m in lib.missing_primitives(task, operator.representation) if m not in chosen]
               if train_missing and operator else [])  # what compose trains: --skill's constituents are not
    with heartbeat(f"compose {task}", lib):
        skill = lib.compose(task, method, weights or None, train_missing,
                            _budget(fine_tune, steps) if fine_tune is not None else None, _budget(episodes, steps),
                            seed, fine_tuning=settings, skills=chosen or None)
    final = lib.skill_info(skill)
    composed = final if fine_tune is None else lib.skill_info(
        next(p.skill for p in final.parents if p.role == "fine-tuned-from"))
    kept = ("" if composed.fidelity is None else
            f" (distilled into one network: it keeps the most likely action in {composed.fidelity:.1%} of states)")
    if missing:
        err.print(f"trained the missing constituents first: {', '.join(missing)} ({episodes} x {steps:,} steps each)")
    parents = ", ".join(f"{p.task} skill {p.skill}" for p in composed.parents if p.role == "constituent")
    err.print(f"composed {task} by method {method} from {parents}: skill {composed.id}{kept}"
              + ("" if fine_tune is None else f"; fine-tuned it for {plural(fine_tune, 'episode')} of {steps:,} "
                                              f"steps: skill {skill}"))
    print(json.dumps({"task": task, "skill": skill, "composed": composed.id}))


@app.command()
@handled
def solve(task: str = typer.Argument(..., help="A task of the library: a primitive, an AND or an OR."),
          target: float | None = typer.Option(None, help="Normalized target, (x − random) / (scratch − random) "
                                              "against the task's best skill learned from scratch (e.g. 0.95)."),
          target_reward: float | None = typer.Option(None, help="Target as a reward per check episode instead."),
          cap: int = typer.Option(100_000, help="Most training steps solve may spend on the task."),
          increment: int = typer.Option(5_000, help="Training steps per fine-tuning or scratch increment."),
          fine_tune_cap: int | None = typer.Option(None, help="Most of the cap spent fine-tuning a reused or "
                                                   "composed start before learning from scratch (default: cap / 4)."),
          give_up_early: bool = typer.Option(True, "--give-up-early/--fine-tune-to-cap",
                                             help="Leave a fine-tuned start for scratch once its check has "
                                             "stalled (at its pace it would not reach the target within the "
                                             "fine-tuning cap), or fine-tune it to the cap whatever it does."),
          check_trials: int = typer.Option(5, help="Trials of each check."),
          check_episodes: int = typer.Option(2, help="Episodes of each check trial."),
          check_steps: int = typer.Option(2000, help="Steps per check episode."),
          arena: str | None = typer.Option(None, help="Check in this arena (default: the task's test arena for a "
                                           "compound, its scaffold for a primitive)."),
          seed: int = typer.Option(0, min=0, max=MAX_SEED, help="Seed of the runs solve trains."),
          constituent_episodes: int = typer.Option(20, help="Episodes of each constituent with no skill yet, "
                                                   "trained first (as compose --train-missing does)."),
          constituent_steps: int = typer.Option(5000, help="Steps per episode of those constituents."),
          actions: Actions = "mean",
          workers: Workers = None,
          no_wait: NoWait = False,
          as_json: Json = False) -> None:
    """Get a skill of TASK that meets a target, as cheaply as the library allows: reuse a stored skill that
    meets it; else compose the constituents' skills (the operator the stored evaluations favour) or take the
    best constituent alone; fine-tune in increments; learn from scratch only as a last resort. Constituents
    with no skill yet are trained first. Every step is stored with its lineage, so a second call spends
    nothing. Exit code 1 if the cap stops it first.

    Example: lifelong solve C1 --target-reward 150 --cap 50000
    """
    from lifelong.measure.trials import by_mean

    check = lifelong.Check(check_trials, check_episodes, check_steps, arena=arena, deterministic=by_mean(actions))
    lib = _library()
    lib.trainer.wait = not no_wait
    solver = lib.solver(check, lifelong.Limits(increment, cap, fine_tune_cap, give_up_early), workers=workers)
    with heartbeat(f"solve {task}", lib, solver.progress):
        sol = solver.solve_task(task, target, target_reward, seed, _budget(constituent_episodes, constituent_steps))
    for step in (h for h in sol.history if h.action == "train-constituent"):
        err.print(f"trained {step.note.split()[0]} first: skill {step.skill}, {step.steps:,} steps")
    if as_json:
        print(json.dumps(sol.to_dict()))
    else:
        rich_table = Table("step", "skill", "method / note", "training steps", "total", "check reward",
                           title=f"solve {sol.task}: target {sol.target:.1f} per check episode")
        for h in sol.history:
            rich_table.add_row(h.action, str(h.skill), " ".join(x for x in (h.method and f"m{h.method}"
                               if h.method in ("1", "2") else h.method, h.note) if x), f"{h.steps:,}",
                               f"{h.total_steps:,}", f"{h.reward:.1f}")
        out.print(rich_table)
    err.print(f"{sol.task}: skill {sol.skill}, {sol.verdict}; {sol.steps:,} training steps, "
              f"{sol.check_steps:,} check steps")
    if not sol.met:
        raise typer.Exit(1)


@app.command()
@handled
def evaluate(target: str = typer.Argument(..., help="A task name (its latest skill), a skill id or an "
                                                    "experiment's run tag."),
             arena: str | None = typer.Option(None, help="Default: the task's test arena for a compound, its "
                                                       "scaffold for a primitive."),
             trials: Trials = 10,
             episodes: int = typer.Option(5, help="Episodes per trial (the reward is summed per episode)."),
             steps: int = typer.Option(2000, help="Steps per episode."),
             seed: EvalSeed = 10_000,
             random: bool = typer.Option(False, "--random", help="Evaluate the uniform random policy on the task "
                                         "instead: a baseline on the same seeds, kept so that skills tested on them "
                                         "get a normalized score."),
             on: str | None = typer.Option(None, "--on", help="Score the skill on this task's reward instead of "
                                           "its own (a constituent on its compound's), in that task's arena."),
             actions: Actions = "mean",
             as_json: Json = False) -> None:
    """Evaluate a skill: average reward per episode +/- std over trials; stored in the knowledge base.

    Example: lifelong evaluate C1 --trials 10 --json ; lifelong evaluate C1 --random ;
    lifelong evaluate quick/C1/scratch/t1 --trials 1 --seed 50001 ; lifelong evaluate p1 --on C1 ;
    lifelong evaluate B1 --actions drawn
    """
    from lifelong.measure.trials import by_mean

    deterministic = by_mean(actions)
    lib = _library()
    kw = {"arena": arena, "trials": trials, "episodes": episodes, "steps": steps, "seed": seed}
    if random:
        if lib.skill_reference(target) is not None:
            raise InputError("--random takes a task name, not a skill")
        if on is not None:
            raise InputError("--on scores a skill on another task's reward; --random already takes the task")
        result = lib.evaluate_random(lib.task(target).name, **kw)
    else:
        result = lib.evaluate(target, lib.task(on).name if on is not None else None, **kw,
                              deterministic=deterministic)
    if as_json:
        print(json.dumps(result.to_dict()))
    else:
        if random:
            who = f"{result.task} random policy"
        else:
            own = lib.skill_info(result.skill).task
            who = f"skill {result.skill}" + (f" ({own}'s) on {result.task}'s reward" if own != result.task
                                             else f" of {result.task}")
        out.print(f"{who} in {result.arena}: "
                  f"{result.mean_reward_per_episode:.1f} ± {result.std_reward_per_episode:.1f} "
                  f"per episode ({plural(trials, 'trial')} × {plural(episodes, 'episode')} × {plural(steps, 'step')})")


@app.command()
@handled
def diagnose(task: str = typer.Argument(..., help="A compound task."),
             skill: int | None = typer.Option(None, help="The composed skill to explain (default: the task's "
                                                         "newest composed skill)."),
             arena: str | None = typer.Option(None, help="Default: the task's test arena."),
             trials: int = typer.Option(5, help="Trials the composed robot runs."),
             steps: int = typer.Option(2000, help="Steps per trial."),
             figure: Path | None = typer.Option(None, help="Write the dwell spots on a top view to this PNG."),
             as_json: Json = False) -> None:
    """Why a composition fails: the compound's kind (complementary, contradictory or disjoint), the constituents'
    conflicts, each one's failure share, the interpolation barrier between their weights, and where the composed
    robot gets stuck. Only the kind is stored (the report and `show` carry it).

    Example: lifelong diagnose C1 --figure out/c1_dwell.png
    """
    result = _library().diagnose(task, skill, arena, trials, steps, figure=figure)
    if as_json:
        print(json.dumps(result.to_dict()))
        return
    out.print(f"[bold]{result.task}[/bold] skill {result.skill} in {result.arena}, {result.steps:,} robot-steps")
    if result.kind is not None:
        k = result.kind
        out.print(f"kind: [bold]{k.kind}[/bold] (agree {k.agree:.0%}, opposed {k.opposed:.0%}, one indifferent "
                  f"{k.indifferent:.0%}, different {k.other:.0%} of visited states"
                  + (f"; mean of {len(k.pairs)} pairs" if len(k.pairs) > 1 else "") + ")")
        for pair in k.pairs if len(k.pairs) > 1 else ():
            out.print(f"  {pair.a} & {pair.b}: {pair.kind} (agree {pair.agree:.0%}, opposed {pair.opposed:.0%}, "
                      f"indifferent {pair.indifferent:.0%}, different {pair.other:.0%})")
    out.print(f"conflict rate: {result.conflict_rate:.0%} of visited states, weighted by visits, have the "
              "constituents wanting different actions")
    table = Table("features on", "share of steps", *result.failure_share, "composed skill")
    for c in result.conflicts:
        table.add_row(" ".join(c.features_on) or "(none)", f"{c.share:.1%}", *c.wanted.values(), c.chosen)
    out.print(table)
    out.print("failure share (steps on which the constituent's own reward is negative): "
              + ", ".join(f"{k} {v:.0%}" for k, v in result.failure_share.items()))
    for pair, curve in result.barrier.items():
        a, b = pair.split("|")
        out.print(f"interpolation {a} -> {b} (reward per step at 0, 1/4, 1/2, 3/4, 1): "
                  + " ".join(f"{v:.3f}" for v in curve) + f"; barrier {result.barrier_height[pair]:.3f}")
    spots = ", ".join(f"({d.x:.2f}, {d.y:.2f}) {d.steps} steps" for d in result.dwell[:5]) or "none"
    out.print(f"dwell spots (>= 100 steps in a 5 cm cell): {spots}")
    if result.figure:
        out.print(f"figure: {result.figure}")


_SPARK = "▁▂▃▄▅▆▇█"


def _sparkline(values: list[float]) -> str:
    if not values:
        return ""
    lo, hi = min(values), max(values)
    return "".join(_SPARK[int((v - lo) / (hi - lo + 1e-12) * (len(_SPARK) - 1))] for v in values)


@app.command()
@handled
def report(tasks: list[str] = typer.Option([], "--task", help="Only these tasks (repeat)."),
           html: Path | None = typer.Option(None, "--html", help="Write the library as a static site to this "
                                            "folder instead (index.html; it replaces the site there)."),
           trajectories: bool = typer.Option(True, "--trajectories/--no-trajectories", help="--html: draw each "
                                             "task's best skill's path in its test arena (runs the simulator)."),
           logs: Path | None = typer.Option(None, "--logs", help="--html: the folder `train --log-dir` wrote, so "
                                            "that skill pages link their training logs."),
           as_json: Json = False) -> None:
    """The skill library as a tree: compounds under their constituents' names, skills with lineage; the built-in
    tasks not stored yet are listed too, marked as built in. With --html, a site of plain pages to open in a
    browser: every task, skill and stored experiment, lineage graphs, curves and normalized scores.

    Example: lifelong report ; lifelong report --task C1 --task p1 ; lifelong report --html out/site
    """
    if html is not None:
        _report_site(html, tasks, trajectories, logs, as_json)
        return
    if logs is not None or not trajectories:
        raise InputError("--logs and --no-trajectories are options of report --html")
    data = _library(read_only=True).report(builtin=True)
    unknown = set(tasks) - {t.name for t in data}
    if unknown:
        raise InputError(f"no task named {', '.join(sorted(unknown))} in the library")
    if tasks:
        data = [t for t in data if t.name in tasks]
    if as_json:
        print(json.dumps([t.to_dict() for t in data]))
        return
    out.print(_report_tree(data))


def _report_site(html: Path, tasks: list[str], trajectories: bool, logs: Path | None, as_json: bool) -> None:
    from lifelong.tools.site import site_folder, write_site

    if tasks:
        raise InputError("--task picks tasks of the text report; report --html writes every task")
    if logs is not None and not logs.is_dir():
        raise InputError(f"--logs {logs}: no such folder; give the folder `lifelong train --log-dir` wrote")
    site_folder(html)  # before the knowledge base is opened: a folder it cannot write is refused at once
    site = write_site(_library(read_only=True), html, trajectories, logs)
    err.print(f"wrote {html / 'index.html'}: {plural(site.pages, 'page')} ({plural(site.tasks, 'task')}, "
              f"{plural(site.skills, 'skill')}, {plural(site.experiments, 'experiment')}) in {site.wall_time_s:.1f}s")
    if as_json:
        print(json.dumps(site.to_dict()))


def _report_tree(data: list[TaskView]) -> Tree:
    """Primitives first, each listing the compounds built on it; every compound with its constituents; under
    each skill, the skills it was made from (its lineage)."""
    tree = Tree("[bold]skill library[/bold]")
    users: dict[str, list[str]] = {}
    for task in data:
        for c in task.constituents:
            users.setdefault(c, []).append(task.name)
    for task in sorted(data, key=lambda t: t.kind != "primitive"):
        label = f"[bold]{task.name}[/bold] ({task.kind}) {task.description}"
        if task.constituents:
            label += f" = {(' ∧ ' if task.kind == 'and' else ' ∨ ').join(task.constituents)}"
        if task.measured_kind:
            label += f" [italic]{task.measured_kind['kind']}[/italic]"
        if task.builtin:
            label += "  [dim](built in)[/dim]"
        if users.get(task.name):
            label += f"  [dim]used by {', '.join(users[task.name])}[/dim]"
        node = tree.add(label)
        for k in task.skills:
            ev = k.last_evaluation
            origin = {"trained": "trained from scratch", "composed": f"composed by method {k.method}"}.get(
                k.origin, k.origin)
            budget = "{} × {:,} steps".format(*map(int, k.budget.split("x"))) if k.budget else None
            text = (f"v{k.version} (skill {k.id}) {origin}, representation {k.representation}"
                    + (f", {budget}" if budget else "")
                    + (f" | last test: {ev.mean:.0f} ± {ev.std:.0f} per episode on {ev.task}'s reward in {ev.arena}"
                       if ev else "")
                    + (f" | training curve {_sparkline(k.curve)}" if k.curve else ""))
            skill_node = node.add(text)
            for parent in k.parents:
                skill_node.add(f"[dim]from {parent}[/dim]")
    return tree


@app.command()
@handled
def show(target: str = typer.Argument(..., help="A task name, a skill id or an experiment's run tag."),
         as_json: Json = False) -> None:
    """Everything stored about a task (definition, skills) or a skill (lineage, run, evaluations).

    Example: lifelong show C1 ; lifelong show 7 --json ; lifelong show paper/p2/scaffolded/rep1/t0
    """
    lib = _library(read_only=True)
    skill = lib.skill_reference(target)
    info = (lib.skill_info(skill) if skill is not None else lib.task_info(target)).to_dict()
    if as_json:
        print(json.dumps(info))
        return
    table = Table(show_header=False, box=None)
    for key, value in info.items():
        if key in ("skills", "evaluations", "parents") and value:
            value = "\n".join(json.dumps(v) for v in value)
        elif key == "run" and value:
            value = (f"{value['episodes']} x {value['steps_per_episode']} steps in {value['wall_time_s']:.1f}s, "
                     f"curve {_sparkline(value['episode_rewards'])}")
        table.add_row(f"[bold]{key}[/bold]", str(value))
    out.print(table)


@app.command("export")
@handled
def export(skills: list[str] = typer.Argument(..., help="Skill ids or experiment run tags."),
           to: Path = typer.Option(..., "--to", help="The bundle file to write (a zip).")) -> None:
    """Write skills, with their whole lineage (the skills they were made from), their tasks and arenas and their
    initial networks, to a bundle another library can import: JSON and safetensors, a sha256 for every part.

    Example: lifelong export 7 quick/C1/scratch/t0 --to out/c1.lifelong.zip
    """
    lib = _library()
    ids = []
    for target in skills:
        skill = lib.skill_reference(target)
        if skill is None:
            raise InputError(f"{target!r} is not a skill id or run tag (`lifelong show TASK` lists a task's skills)")
        ids.append(skill)
    written = lib.export_skills(ids, to)
    err.print(f"wrote {to}: {plural(len(written), 'skill')} (lineage included)")
    print(json.dumps({"bundle": str(to), "skills": written}))


@app.command("import")
@handled
def import_(bundle: Path = typer.Argument(..., help="A bundle written by `lifelong export`.")) -> None:
    """Read a bundle into this knowledge base: every part verified, ids mapped, lineage kept; a task of the same
    name must have the same definition. Rewards are not code in a bundle: the command names any it cannot find.

    Example: lifelong --db other.db import out/c1.lifelong.zip
    """
    from lifelong.rooms.bundle_check import check_bundle

    check_bundle(bundle)  # before the knowledge base is opened: a refused bundle leaves no new file behind
    try:
        lib = _library()
        with heartbeat(f"import {bundle}", lib):
            result = lib.import_skills(bundle)
    except BaseException:  # a refusal, or a failure: the file the import made (its schema only) goes
        _remove_created()
        raise
    added = len(result.skills) - len(result.reused_skills)
    err.print(f"imported {plural(added, 'skill')} ({len(result.reused_skills)} already here), "
              f"{plural(len(result.tasks_added), 'new task')}")
    for ref in result.missing_rewards:
        err.print(f"note: reward {ref} is not registered in this process; install or load the plugin that provides "
                  "it (the 'lifelong.rewards' entry-point group) before training or evaluating its tasks")
    print(json.dumps(result.to_dict()))


@app.command()
@handled
def demo(scale: str = typer.Option("standard", help="standard (50 x 20,000 training steps, short tests; about a "
                                                   "minute) | quick (20 x 5,000) | paper (50 x 20,000, 10 trials)."),
         out_dir: Path = typer.Option(Path("out/demo"), help="Where the figure goes.")) -> None:
    """The main job: train p1-p3 once in their scaffolds; for C1-C4, compose a skill from them, fine-tune it
    briefly, and learn the compound from scratch; test all in Test_Arena_4 on the same seeds, with each
    constituent alone and a random policy; count the steps each path spent and say what the numbers show.

    Example: lifelong demo
    """

    err.print(f"running the demo at scale {scale} (runs already in the knowledge base are reused)...")
    lib = _library()
    with heartbeat(f"demo at scale {scale}", lib):
        result = lifelong.demo.run_demo(lib, scale, out_dir)
    steps = result.steps
    table = Table(title="Score on each compound's reward, normalized: (x − random) / (scratch − random); 1 is as "
                        "good as learning the compound from scratch, 0 no better than random")
    for col in ("task", f"learned from scratch ({steps.scratch:,} steps)", "composed, method 1 (0 steps)",
                f"composed + fine-tuned ({steps.fine_tune:,} steps)", "best constituent alone", "random"):
        table.add_column(col, justify="right")
    def cell(row, summary) -> str:
        value = row.normalized(summary)
        score = "" if value is None else f"{value:.2f} "
        return f"{score}[dim]({summary.mean_reward_per_episode:.0f} ± {summary.std_reward_per_episode:.0f})[/dim]"

    for r in result.rows:
        table.add_row(r.task + ("" if r.compound else " *"), cell(r, r.scratch), cell(r, r.composed),
                      cell(r, r.fine_tuned), f"{cell(r, r.alone[r.best_alone])} {r.best_alone}", cell(r, r.random))
    out.print(table)
    out.print(f"[dim]In brackets: reward per episode, mean ± std over {plural(result.trials, 'test trial')} of "
              f"{result.test_episodes} × {result.test_steps:,} steps in Test_Arena_4, the same seeds for every "
              f"policy. The primitives were trained once ({steps.primitive:,} steps each). * not really compound: "
              "one constituent alone does its job.[/dim]")
    out.print()
    for line in result.story:
        out.print(line)
    out.print()
    out.print("[dim]`lifelong report` shows the library this stored; `lifelong experiment table3` the full "
              "comparison.[/dim]")
    err.print(f"figure: {result.figure}; done in {result.wall_time_s:.0f}s")


@plot_app.command("curves")
@handled
def plot_curves(skills: list[int] = typer.Argument(..., help="Skill ids: their training curves are averaged."),
                output: Path = typer.Option(Path("out/curves.png"), "--out", help="PNG to write.")) -> None:
    """Training reward per episode, mean ± std over the given skills (like Fig. 11).

    Example: lifelong plot curves 1 2 3 --out out/p1.png
    """
    path = _library().plot_curves(skills, output)
    err.print(f"wrote {path}")


@plot_app.command("trajectory")
@handled
def plot_trajectory(skill: str = typer.Argument(..., help="Skill id or an experiment's run tag."),
                    arena: str | None = typer.Option(None, help="Arena name or .toml path (default: the skill's "
                                                     "task's test arena; the paper's tasks: Test_Arena_4)."),
                    steps: int = typer.Option(1500, min=1, help="Steps to run."),
                    seed: int = typer.Option(10_000, min=0, max=MAX_SEED, help="Start seed."),
                    output: Path = typer.Option(Path("out/trajectory.png"), "--out", help="PNG to write.")) -> None:
    """The skill's path over the arena from a random start, seen from above (like Fig. 10).

    Example: lifelong plot trajectory 7 --arena Test_Arena_1 --out out/c1.png
    """
    lib = _library()
    skill_id = lib.skill_reference(skill)
    if skill_id is None:
        raise InputError(f"{skill!r} is not a skill id or run tag (`lifelong show TASK` lists a task's skills)")
    if arena is None:  # the task's test arena as stored (Test_Arena_4 for the paper's; a robot's own for others)
        spec = lib.task(lib.store.skill_task(skill_id))
        path = lib.evaluator.trajectory_in(skill_id, spec, spec.arena(scaffolded=False), output, steps, seed)
    else:
        path = lib.trajectory_png(skill_id, arena, output, steps, seed)
    err.print(f"wrote {path}")


def _experiment(name: str, run: Callable, *, scale: str, executor: str, workers: int | None, as_json: bool,
                markdown: Path | None, figures: Path, gamma: float | None, learner: str | None, robot: str | None,
                trials: int | None, actions: str, html: Path | None, first_seed: int = 0) -> None:
    """What every experiment command does: check the paths, run it on its knowledge base (reusing finished
    runs), store its result, print its table and write its figures, Markdown and page."""
    from lifelong.arenas.robot_files import load_robot

    from lifelong.paths import output_file, output_folder

    load_robot(robot)  # an unknown robot is refused before anything runs (None: the e-puck)
    scale = lifelong.experiments.with_first_seed(scale, first_seed)
    scale = lifelong.experiments.with_trials(lifelong.experiments.with_actions(scale, actions), trials)
    output_folder(figures, "figures")
    if markdown is not None:
        output_file(markdown, "table")
    if html is not None:
        from lifelong.tools.site import site_folder

        site_folder(html)
    db = _state["db"]
    if db is None:
        db = EXPERIMENTS_DB
        Path(db).parent.mkdir(parents=True, exist_ok=True)
    from lifelong.skills_db import shown_url

    err.print(f"running {name} at scale {scale} in {shown_url(db) if '://' in str(db) else db} "
              "(finished runs there are reused)...")
    lib = _library(db)
    with heartbeat(f"experiment {name}", lib):
        result = run(lib, scale, executor, workers, gamma, learner=learner, robot=robot)
    result_name = lifelong.experiments.result_name(result)
    lib.store.save_experiment(result_name, result)  # `lifelong report --html` shows it
    paths = lifelong.experiments.figures(result, figures)
    text = lifelong.experiments.markdown(result)
    if markdown is not None:
        markdown.parent.mkdir(parents=True, exist_ok=True)
        markdown.write_text(text)
    if as_json:
        print(json.dumps(result))
    else:
        caption, header, rows = lifelong.experiments.table(result)
        rich_table = Table(*header, title=caption)
        for row in rows:
            rich_table.add_row(*row)
        out.print(rich_table)
    if html is not None:
        from lifelong.tools.site import write_experiment_site

        err.print(f"page: {write_experiment_site(result, result_name, html)}")
    err.print(f"figures: {', '.join(map(str, paths))}; wall time {result['wall_time_s']:.0f}s")


FIGURES = Path("out/experiments")


def _table_command(name: str, doc: str) -> None:
    """``experiment table2`` and ``table3``: one signature, each its runner and its help."""

    def command(scale: Scale = "quick", executor: Executor = "process", workers: Workers = None,
                as_json: Json = False, markdown: Markdown = None, figures: Figures = FIGURES, gamma: Gamma = None,
                learner: Learner = None, robot: Robot = None, first_seed: FirstSeed = 0,
                trials: ScaleTrials = None, actions: Actions = "mean", html: Html = None) -> None:
        _experiment(name, getattr(lifelong.experiments, name), scale=scale, executor=executor, workers=workers,
                    as_json=as_json, markdown=markdown, figures=figures, gamma=gamma, learner=learner,
                    robot=robot or "e-puck", trials=trials, actions=actions, html=html, first_seed=first_seed)

    command.__name__, command.__doc__ = f"experiment_{name}", doc
    experiment_app.command(name)(handled(command))


_table_command("table2", """Table II: the robot's three primitives trained in their scaffolds vs in the test arena, with
    representations #1 and #2.

    Example: lifelong experiment table2 --scale quick --markdown out/table2.md
    """)
_table_command("table3", """Table III: the robot's four compounds composed by every operator (and method 1
    fine-tuned) vs learned from scratch, against the best constituent alone and a random policy.

    Example: lifelong experiment table3 --scale quick --markdown out/table3.md ; lifelong experiment table3
    --robot turtlebot3-burger
    """)


@experiment_app.command("finetune")
@handled
def experiment_finetune(scale: Scale = "quick", executor: Executor = "process", workers: Workers = None,
                        as_json: Json = False, markdown: Markdown = None, figures: Figures = FIGURES,
                        gamma: Gamma = None, learner: Learner = None, robot: Robot = None,
                        first_seed: FirstSeed = 0, trials: ScaleTrials = None, actions: Actions = "mean",
                        html: Html = None, fine_tune_robots: FineTuneRobots = None,
                        fine_tune_lr: FineTuneLr = None) -> None:
    """The cost of fine-tuning: each composed start fine-tuned with 1-10 % of scratch's steps, against the
    steps scratch needs to reach 95 % of its final score.

    Example: lifelong experiment finetune --scale quick --fine-tune-robots 4
    """
    settings = (_fine_tuning(fine_tune_robots, fine_tune_lr)
                if fine_tune_robots is not None or fine_tune_lr is not None else None)
    _experiment("finetune", partial(lifelong.experiments.finetune_cost, settings=settings), scale=scale,
                executor=executor, workers=workers, as_json=as_json, markdown=markdown, figures=figures,
                gamma=gamma, learner=learner, robot=robot or "e-puck", trials=trials, actions=actions, html=html,
                first_seed=first_seed)


@experiment_app.command("stream")
@handled
def experiment_stream(stream_file: str | None = typer.Option(None, "--stream", help="A stream file (TOML) or a "
                                                             "built-in one by name (default: the robot's profile's; "
                                                             "the e-puck's is paper, the paper's tasks). Its robot "
                                                             "is the experiment's, which --robot, when given, must "
                                                             "be."),
                      scale: Scale = "quick", executor: Executor = "process", workers: Workers = None,
                      as_json: Json = False, markdown: Markdown = None, figures: Figures = FIGURES,
                      gamma: Gamma = None, learner: Learner = None, robot: Robot = None,
                      trials: ScaleTrials = None, actions: Actions = "mean", html: Html = None,
                      increment: Increment = None) -> None:
    """A lifelong task stream: tasks arrive one after another, and the library (reuse, compose, fine-tune,
    scratch only as a last resort) is measured against learning each from scratch to the same target.

    Example: lifelong experiment stream --stream paper-long-min ; lifelong experiment stream --robot
    turtlebot3-burger
    """
    _experiment("stream", partial(lifelong.experiments.stream, path=stream_file, increment=increment),
                scale=scale, executor=executor, workers=workers, as_json=as_json, markdown=markdown,
                figures=figures, gamma=gamma, learner=learner, robot=robot, trials=trials, actions=actions,
                html=html)


@experiment_app.command("limit")
@handled
def experiment_limit(limit_file: str | None = typer.Option(None, "--limit-file", help="A limit file (TOML) or a "
                                                           "built-in one by name (default: the robot's profile's; "
                                                           "the e-puck's is p1-p3; a longer one: "
                                                           "examples/limit/p1-p6.toml)."),
                     scale: Scale = "quick", executor: Executor = "process", workers: Workers = None,
                     as_json: Json = False, markdown: Markdown = None, figures: Figures = FIGURES,
                     gamma: Gamma = None, learner: Learner = None, robot: Robot = None,
                     trials: ScaleTrials = None, actions: Actions = "mean", html: Html = None,
                     increment: Increment = None) -> None:
    """The composition limit: ANDs of n = 2 .. 6 primitives, each composed by the file's operators, against
    scratch: where averaging stops working.

    Example: lifelong experiment limit --limit-file examples/limit/p1-p6.toml
    """
    _experiment("limit", partial(lifelong.experiments.limit, path=limit_file, increment=increment),
                scale=scale, executor=executor, workers=workers, as_json=as_json, markdown=markdown,
                figures=figures, gamma=gamma, learner=learner, robot=robot, trials=trials, actions=actions,
                html=html)


@experiment_app.command("kinds")
@handled
def experiment_kinds(compound: list[str] = typer.Option([], "--compound", help="Only this compound (repeat; "
                                                        "default all 12)."),
                     scale: Scale = "quick", executor: Executor = "process", workers: Workers = None,
                     as_json: Json = False, markdown: Markdown = None, figures: Figures = FIGURES,
                     gamma: Gamma = None, learner: Learner = None, robot: Robot = None, first_seed: FirstSeed = 0,
                     trials: ScaleTrials = None, actions: Actions = "mean", html: Html = None) -> None:
    """Compounds of every kind (contradictory, complementary, disjoint) and ORs, every operator against
    scratch, with each compound's measured kind.

    Example: lifelong experiment kinds --compound K1
    """
    _experiment("kinds", partial(lifelong.experiments.kinds, compounds=compound or None), scale=scale,
                executor=executor, workers=workers, as_json=as_json, markdown=markdown, figures=figures,
                gamma=gamma, learner=learner, robot=robot or "e-puck", trials=trials, actions=actions, html=html,
                first_seed=first_seed)


ResultsDir = typer.Option(Path("docs/results"), "--dir", help="Where the stored results are.")
ResultsDoc = typer.Option(Path("docs/results.md"), "--doc", help="The document whose result blocks are rendered.")


def _render_doc(doc: Path, folder: Path) -> list[str]:
    """Rewrite ``doc``'s result blocks from the stored results; the names of the blocks it holds."""
    from lifelong.experiments import records

    if not doc.is_file():
        raise InputError(f"{doc}: no such document (run from the repository's root, or give --doc)")
    text = doc.read_text()
    names = records.blocks_in(text)
    missing = [n for n in names if not records.path_of(n, folder).is_file()]
    if missing:
        raise InputError(f"{doc} has result blocks with no stored result in {folder}: {', '.join(missing)}")
    doc.write_text(records.rendered(text, [records.load(n, folder) for n in names]))
    return names


@results_app.command("record")
@handled
def results_record(name: str = typer.Argument(..., help="The result's name (its file: DIR/NAME.json)."),
                   command: list[str] = typer.Argument(..., help="The lifelong arguments after `--`: experiment "
                                                       "... (no --db, --figures or --json: the rerun adds them)."),
                   folder: Path = ResultsDir, doc: Path = ResultsDoc) -> None:
    """Run an experiment into a scratch knowledge base and keep its result as data, with its command, commit,
    date, machine, wall time and every skill's sha256; then render DOC's block of it, if DOC has one.

    Example: lifelong results record stream-paper-quick -- experiment stream --scale quick
    """
    from lifelong.experiments import records

    if not re.fullmatch(r"[\w.-]+", name):
        raise InputError(f"a result's name holds letters, digits, '_', '.' and '-' only, got {name!r}")
    record = records.rerun(name, command)
    err.print(f"wrote {records.save(record, folder)} ({record.wall_time_s:,.0f} s)")
    if doc.is_file() and name in records.blocks_in(doc.read_text()):
        _render_doc(doc, folder)
        err.print(f"rendered its table in {doc}")


@results_app.command("check")
@handled
def results_check(names: list[str] = typer.Argument(None, help="Stored results to check (default: all)."),
                  update: bool = typer.Option(False, "--update", help="Store the rerun's result instead, and "
                                              "render DOC's tables from it."),
                  folder: Path = ResultsDir, doc: Path = ResultsDoc) -> None:
    """Rerun each stored result's command into a scratch knowledge base and compare every step count, score and
    skill sha256 with the stored one, exactly; print what differs, row by row; exit 1 if anything does.

    Example: lifelong results check stream-paper-quick ; lifelong results check --update
    """
    from lifelong.experiments import records

    names = names or records.stored_names(folder)
    if not names:
        raise InputError(f"no stored results in {folder}: `lifelong results record NAME -- experiment ...` first")
    stored = [records.load(n, folder) for n in names]  # every name checked before anything runs
    drifted = 0
    for record in stored:
        fresh = records.rerun(record.name, record.command)
        diff = records.differences(record, fresh)
        if update:
            records.save(fresh, folder)
        if diff:
            drifted += 1
            out.print(f"{record.name}: {plural(len(diff), 'value')} {'differs' if len(diff) == 1 else 'differ'} from "
                      f"{records.path_of(record.name, folder)} "
                      f"(stored {record.date}, commit {record.commit}):", markup=False)
            for line in diff:
                out.print(f"  {line}", markup=False)
        else:
            out.print(f"{record.name}: the rerun gives the stored result exactly ({fresh.wall_time_s:,.0f} s)")
    if update and doc.is_file():
        _render_doc(doc, folder)
    if drifted and not update:
        err.print(f"{drifted} of {plural(len(stored), 'result')} drifted: `lifelong results check --update` stores "
                  "the reruns (say in docs/notes/ what moved them)")
        raise typer.Exit(1)


@results_app.command("render")
@handled
def results_render(folder: Path = ResultsDir, doc: Path = ResultsDoc) -> None:
    """Rewrite DOC's result blocks from the stored results (no rerun): what a test holds DOC to.

    Example: lifelong results render
    """
    names = _render_doc(doc, folder)
    err.print(f"rendered {plural(len(names), 'result block')} in {doc}")


HEARTBEAT_S = 60.0
"""How often a long command says it is still going when stderr is not a terminal (a log, a CI job)."""


def runs_left(finished: list[int], total: int) -> Callable[[float], str]:
    """A heartbeat's progress for ``total`` runs, ``len(finished)`` of them done: how many, and the time left
    at the pace so far."""
    def say(elapsed: float) -> str:
        n = len(finished)
        pace = f", about {elapsed / n * (total - n) / 60:.0f} min left" if 0 < n < total else ""
        return f"{n} of {plural(total, 'run')} done{pace}"
    return say


@contextmanager
def heartbeat(what: str, lib: lifelong.Library, progress: Callable[[float], str] | None = None) -> Iterator[None]:
    """While a long command runs with stderr not a terminal (where no progress bar shows: a log, a CI job, a
    pipe), a line about once a minute: the time so far, what is done and left (``progress(seconds so far)``,
    where the command counts its work), and the skills the knowledge base holds."""
    if err.is_terminal:
        yield
        return
    done, start = threading.Event(), time.monotonic()

    def beat() -> None:
        while not done.wait(HEARTBEAT_S):
            elapsed = time.monotonic() - start
            try:
                held = f"; {plural(lib.store.skill_count(), 'skill')} in the knowledge base"
            except Exception:  # a read that fails now and then (a busy database) must not stop the command
                held = ""
            counted = f"; {progress(elapsed)}" if progress is not None else ""
            err.print(f"{what}: still running, {elapsed / 60:.0f} min so far{counted}{held}")

    thread = threading.Thread(target=beat, daemon=True)
    thread.start()
    try:
        yield
    finally:
        done.set()


@bench_app.command("update")
@handled
def bench_update(batch: int = typer.Option(512, min=1, help="Samples per gradient step."),
                 as_json: Json = False) -> None:
    """The learner's gradient step: hand-written against torch autograd, for the paper's network, a 64-64 one
    and a Gaussian head.

    Example: lifelong bench update --json
    """
    rows = lifelong.bench.bench_update(batch)
    if as_json:
        print(json.dumps(rows))
        return
    table = Table("network", "hand-written samples/s", "torch autograd samples/s", "speedup",
                  title=f"A2C gradient step, batches of {batch}, one core")
    for r in rows:
        table.add_row(r["network"], f"{r['hand_written_samples_per_s']:,.0f}", f"{r['autograd_samples_per_s']:,.0f}",
                      f"{r['speedup']:.1f}x")
    out.print(table)


@bench_app.command("db")
@handled
def bench_db(skills: int = typer.Option(1000, min=1, help="Skills in the temporary library."),
             url: str | None = typer.Option(None, "--url", help="Also measure on this empty database (e.g. a "
                                            "PostgreSQL URL), beside a temporary SQLite file."),
             as_json: Json = False) -> None:
    """Knowledge-base speed: ms to store a skill, seconds for the library report over N skills and for its site
    (report --html, without and with the best skills' trajectories).

    Example: lifelong bench db --skills 1000 ; lifelong bench db --url postgresql+psycopg://me@localhost/empty
    """
    results = [lifelong.bench.bench_db(skills)] + ([lifelong.bench.bench_db(skills, url)] if url else [])
    if as_json:
        print(json.dumps(results[0] if len(results) == 1 else results))
        return
    for result in results:
        out.print(f"{result['backend']}: store a skill (weights + run + lineage in one transaction, then an "
                  f"evaluation): {result['store_ms_per_skill']:.2f} ms; library report over "
                  f"{result['report_skills']} skills: {result['report_s']:.3f} s; its site (report --html): "
                  f"{result['html_s']:.2f} s, {result['html_with_trajectories_s']:.2f} s with trajectories")


@bench_app.command("env")
@handled
def bench_env(steps: int = typer.Option(2000, min=100, help="Steps per timing round."),
              arena: str | None = typer.Option(None, "--arena", help="Also time this arena (name or .toml path), "
                                               "as ratios to Test_Arena_4 in the same run."),
              robot: Robot = None,
              as_json: Json = False) -> None:
    """Simulator speed: pymunk floor, single env, batched env at 1/16/64/128 robots; with --robot, also that
    robot in its profile's test arena (turtlebot3-burger: Burger_Test_Arena), as --arena does.

    Example: lifelong bench env --robot turtlebot3-burger ; lifelong bench env --arena
    examples/plugins/lifelong-extras/lifelong_extras/arenas/Crowd_Arena.toml
    """
    if robot is not None:
        if arena is not None:
            raise InputError("give --robot or --arena, not both: --robot times its robot's built-in test arena")
        arena = lifelong.bench.robot_arena(robot)
    result = lifelong.bench.bench_env(steps, arena=arena)
    if as_json:
        print(json.dumps(result))
        return
    out.print(f"floor (pymunk step + 8 ray queries): {result['floor_us_per_step']:.1f} us/step")
    out.print(f"single gymnasium env: {result['single_us_per_step']:.1f} us/step "
              f"({result['single_over_floor']:.2f}x the floor)")
    for n, rate in result["batched"].items():
        out.print(f"batched, {n:>3} robots: {rate:>10,.0f} robot-steps/s "
                  f"({result['batched_over_single'][n]:.1f}x the single env)")
    other = result.get("other")
    if other:
        out.print(f"{other['arena']} ({other['robot']}, {other['blue_robots']} blue robots, {other['lights']} "
                  "lights): single env "
                  f"{other['single_us_per_step']:.1f} us/step ({other['single_over_default']:.2f}x Test_Arena_4's)")
        for n, rate in other["batched"].items():
            out.print(f"  batched, {n:>3} robots: {rate:>10,.0f} robot-steps/s "
                      f"({other['batched_over_default'][n]:.2f}x Test_Arena_4's)")


@bench_app.command("eval")
@handled
def bench_eval(groups: int = typer.Option(11, min=1, help="Policies, each tested on its own trials."),
               trials: int = typer.Option(10, min=1, help="Robots per policy."),
               steps: int = typer.Option(2000, min=10, help="Steps per robot."),
               robot: Robot = None,
               as_json: Json = False) -> None:
    """Test-phase speed: each policy in its own world vs all in one batched world (what experiments do), on the
    robot's fourth compound (the e-puck's C4 in Test_Arena_4, the Burger's B4 in Burger_Test_Arena).

    Example: lifelong bench eval --robot turtlebot3-burger --groups 20 --json
    """
    from lifelong.arenas.robot_files import load_robot

    load_robot(robot or "e-puck")  # an unknown robot is refused before anything runs
    result = lifelong.bench.bench_eval(groups, trials, steps, robot)
    if as_json:
        print(json.dumps(result))
        return
    out.print(f"{result['robot']}, {groups} policies x {trials} trials x {steps} steps in {result['arena']}: "
              f"separately {result['separate_s']:.2f} s, in one world {result['together_s']:.2f} s "
              f"({result['speedup']:.1f}x, {result['robot_steps_per_s']:,.0f} robot-steps/s)")


@bench_app.command("train")
@handled
def bench_train(robots: int = typer.Option(64, min=1, help="Parallel robots."),
                steps: int = typer.Option(100_000, min=1000, help="Training steps for our A2C."),
                log_overhead: bool = typer.Option(False, "--log-overhead",
                                                  help="Also measure training with logs (train --log-dir)."),
                learner: Learner = None,
                robot: Robot = None,
                as_json: Json = False) -> None:
    """Trainer speed: our learner (a2c or ppo) vs Stable-Baselines3's same algorithm, network and batch (the
    'bench' extra) on the same env and robots: the robot's first primitive in its scaffold (the e-puck's p1,
    the Burger's b1).

    Example: lifelong bench train --robots 64 --json ; lifelong bench train --learner ppo ; lifelong bench train
    --robot turtlebot3-burger
    """
    from lifelong.profiles import profile

    learner = learner or profile(robot).learner
    if learner not in ("a2c", "ppo"):
        raise InputError(f"bench train compares a2c or ppo with Stable-Baselines3's, got {learner!r}")
    result = lifelong.bench.bench_train(robots, steps, log_overhead=log_overhead, learner=learner, robot=robot)
    if as_json:
        print(json.dumps(result))
        return
    name = learner.upper()
    out.print(f"our {name}, {robots} robots, {result['task']} on the {result['robot']} (hidden "
              f"{'x'.join(map(str, result['hidden']))}): {result['steps_per_s']:,.0f} training steps/s")
    if log_overhead:
        out.print(f"with training logs: {result['logged_steps_per_s']:,.0f} steps/s "
                  f"({result['log_overhead']:.1%} slower: median of 5 alternating rounds)")
    if result["sb3_steps_per_s"]:
        out.print(f"Stable-Baselines3 {name}: {result['sb3_steps_per_s']:,.0f} steps/s ({result['speedup']:.1f}x)")
    else:
        out.print("Stable-Baselines3 not installed: pip install 'lifelong[bench]'", markup=False)


if __name__ == "__main__":
    sys.exit(app())
