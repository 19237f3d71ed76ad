"""How big an experiment is: budgets, trials, test length, and the learner settings that suit that size."""

from __future__ import annotations

from dataclasses import dataclass, replace

from lifelong.agents.config import A2CConfig, Budget
from lifelong.agents.learners import robot_defaults
from lifelong.arenas.robot_files import EPUCK
from lifelong.errors import InputError


@dataclass(frozen=True)
class Scale:
    """An experiment's size. ``paper``: 50 x 20,000 steps, 10 trials, tests of 50 x 20,000 steps."""

    name: str
    episodes: int
    steps: int
    trials: int
    test_episodes: int
    test_steps: int
    n_steps: int = A2CConfig.n_steps
    """Steps per robot between updates. 32 at the paper scale, where longer rollouts learn the compounds far
    better; 8 at the quick scale, where 32 leaves p2 too few updates (docs/tasks.md)."""
    gamma: float = A2CConfig.gamma
    """Discount, 0.9 at both scales; ``lifelong experiment --gamma`` runs a table with another one."""
    learner: str = "a2c"
    """Who trains every run (``lifelong experiment --learner ppo``): A2C's updates take ``n_steps`` per robot,
    PPO's rollouts keep its own (64 per robot)."""
    robot: str = EPUCK
    """Whose tasks the experiment runs (``--robot``); another robot than the e-puck learns with
    :func:`~lifelong.agents.learners.robot_defaults` (PPO, two hidden layers of 64)."""
    first_seed: int = 0
    """Trial i trains from seed ``first_seed + i`` and is tested from ``EVAL_SEED + first_seed + i``
    (``lifelong experiment --first-seed``): another realization of the same experiment."""

    deterministic: bool = True
    """Whether Gaussian skills act by their mean in the tests and solve's checks, or draw as in training
    (``lifelong experiment --actions drawn``). Training is the same either way, so the runs keep their tags;
    the evaluations are stored apart, and so are the solve runs a check stops."""

    def seed(self, trial: int) -> int:
        return self.first_seed + trial

    @property
    def budget(self) -> Budget:
        return Budget(self.episodes, self.steps)

    @property
    def config(self) -> A2CConfig:
        n_steps = self.n_steps if self.learner == "a2c" else None
        return robot_defaults(self.robot, self.learner, gamma=self.gamma, n_steps=n_steps)


SCALES = {
    "quick": Scale("quick", 20, 5_000, 5, 20, 1_000),
    "paper": Scale("paper", 50, 20_000, 10, 50, 20_000, n_steps=32),
}


def with_first_seed(name: str, first_seed: int) -> str:
    """The name of scale ``name`` whose trials start from ``first_seed`` (``paper-from10``), registered in
    :data:`SCALES` so that every experiment takes it by name; its runs are stored apart."""
    if name not in SCALES:
        raise InputError(f"unknown scale {name!r}: choose one of {', '.join(SCALES)}")
    if first_seed < 0:
        raise InputError(f"--first-seed must be 0 or more, got {first_seed}")
    if first_seed == 0:
        return name
    derived = replace(SCALES[name], name=f"{name}-from{first_seed}", first_seed=first_seed)
    SCALES[derived.name] = derived
    return derived.name


def with_trials(name: str, trials: int | None) -> str:
    """The name of scale ``name`` cut (or grown) to ``trials`` trials (``lifelong experiment --trials``),
    registered in :data:`SCALES` under ``paper-trials3``. Its runs keep the scale's own tags: trial i is the
    same run whatever the count, so a later run with more trials reuses these and trains only the new ones."""
    if name not in SCALES:
        raise InputError(f"unknown scale {name!r}: choose one of {', '.join(SCALES)}")
    if trials is None or trials == SCALES[name].trials:
        return name
    if trials < 2:
        raise InputError(f"--trials must be at least 2 (the tables compare trials by a rank test), got {trials}")
    derived = f"{name}-trials{trials}"
    SCALES[derived] = replace(SCALES[name], trials=trials)
    return derived


def with_actions(name: str, actions: str) -> str:
    """The name of scale ``name`` whose tests and checks have Gaussian skills act as ``actions`` says
    (``lifelong experiment --actions``: mean or drawn), registered in :data:`SCALES` under ``paper-drawn``. Its
    runs keep the scale's own tags (the training is the same), and its evaluations are stored by how they drew."""
    from lifelong.measure.trials import by_mean

    if name not in SCALES:
        raise InputError(f"unknown scale {name!r}: choose one of {', '.join(SCALES)}")
    if by_mean(actions):
        return name
    derived = f"{name}-drawn"
    SCALES[derived] = replace(SCALES[name], deterministic=False)
    return derived


def scale_named(name: str, gamma: float | None = None, learner: str | None = None, robot: str = EPUCK) -> Scale:
    """The scale ``name``; with another ``gamma``, learner or robot, renamed (``paper-gamma0.97``, ``quick-ppo``,
    ``quick-turtlebot3-burger``) so that its runs are stored apart from the scale's own and all can share one
    knowledge base. ``learner`` None is the robot's default (a2c on the e-puck, ppo on another robot)."""
    if name not in SCALES:
        raise InputError(f"unknown scale {name!r}: choose one of {', '.join(SCALES)}")
    from lifelong.profiles import profile

    scale, mine = SCALES[name], profile(robot)
    own = mine.learner
    if mine.suffix or robot != scale.robot:  # another robot's runs are named for it (quick-turtlebot3-burger)
        scale = replace(scale, name=f"{scale.name}{mine.suffix}", robot=robot, learner=own)
    learner = learner or own
    if gamma is not None and gamma != scale.gamma:
        scale = replace(scale, name=f"{scale.name}-gamma{gamma:g}", gamma=gamma)
    if learner != scale.learner:
        scale = replace(scale, name=f"{scale.name}-{learner}", learner=learner)
    _ = scale.config  # a gamma out of range or an unknown learner fails here, before anything is trained
    return scale
