"""The paper's evaluation protocol (section 4.1) and the named suites of environments.

Every number is a field of a frozen dataclass so that a run directory can store the resolved
protocol as JSON and a resumed run can check it is continuing the same experiment.
"""

from __future__ import annotations

import dataclasses
import difflib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

# The quick start's environment: it trains in a few minutes on 2 CPU cores (NoisyDMC renders cost
# ~25 ms a frame here, the synthetic dot env draws with numpy). Agents run their "debug" preset.
SMOKE_ENV = "NoisySynthetic/Dot-diverse-v0"
MAX_COUNT = 10**12
"""Bound of every count of a protocol: far past any budget (the paper's is 10^6 env steps), and
small enough that every count has a float."""


@dataclass(frozen=True)
class Protocol:
    """How one run is trained and evaluated."""

    name: str = "paper"
    """Preset this protocol came from (overrides keep the name; `label` tells budgets apart)."""
    total_steps: int = 1_000_000
    """Environment steps to train for (decisions x action repeat, as the paper counts)."""
    eval_every: int = 5_000
    """Evaluate (and checkpoint) every this many environment steps."""
    eval_episodes: int = 10
    """Episodes per evaluation, on the test split (unseen videos)."""
    episode_steps: int | None = 1_000
    """Length of an evaluation (and training) episode in env steps; sets the env kwarg
    ``episode_length``. None keeps the environment's own default."""
    seeds: int = 3
    """Independent runs per (env, agent); seeds are 0..seeds-1 unless given explicitly."""
    deterministic: bool = True
    """Evaluate the deterministic policy (the mode of the action distribution)."""
    train_split: str = "train"
    """Env kwarg ``split`` while training."""
    test_split: str = "test"
    """Env kwarg ``split`` while evaluating."""
    agent_preset: str = "paper"
    """Agent config preset (``Agent.config_preset(name)``) used unless --agent-preset is given."""
    default_envs: tuple[str, ...] = ()
    """Environments run when neither --env nor --suite is given (empty: the paper-diverse suite)."""
    probe_episodes: int = 20
    """Episodes the disentanglement probe collects on the test split at the end of a run (and at
    checkpoints with --probe-checkpoints); 0 turns the probe off."""

    def __post_init__(self) -> None:
        # Types first: a protocol read back from a run's config.json may hold anything, and a bool,
        # a fraction or NaN would pass the comparisons below and label a table "True steps".
        for field_name in ("total_steps", "eval_every", "eval_episodes", "seeds", "probe_episodes", "episode_steps"):
            value = getattr(self, field_name)
            if value is None and field_name == "episode_steps":
                continue
            if not isinstance(value, int) or isinstance(value, bool):
                raise ValueError(f"protocol {field_name} must be a whole number, got {str(value)[:40]!r}")
            if value > MAX_COUNT:
                raise ValueError(
                    f"protocol {field_name} must be <= {MAX_COUNT:.0e}, got about 10^{len(str(value)) - 1}"
                )
        for field_name in ("name", "train_split", "test_split", "agent_preset"):
            if not isinstance(getattr(self, field_name), str):
                raise ValueError(f"protocol {field_name} must be a string, got {str(getattr(self, field_name))[:40]!r}")
        if not isinstance(self.deterministic, bool):
            raise ValueError(f"protocol deterministic must be true or false, got {str(self.deterministic)[:40]!r}")
        if not all(isinstance(env, str) for env in self.default_envs):
            raise ValueError("protocol default_envs must be a list of env IDs")
        for field_name in ("total_steps", "eval_every", "eval_episodes", "seeds"):
            if getattr(self, field_name) < 1:
                raise ValueError(f"protocol {field_name} must be >= 1, got {getattr(self, field_name)}")
        if self.probe_episodes == 1 or self.probe_episodes < 0:
            raise ValueError(f"protocol probe_episodes must be 0 (off) or >= 2, got {self.probe_episodes}")
        if self.episode_steps is not None and self.episode_steps < 1:
            raise ValueError(f"protocol episode_steps must be >= 1 or None, got {self.episode_steps}")

    @property
    def budget(self) -> tuple[Any, ...]:
        """What makes two runs comparable: the numbers of training and evaluation, the policy
        evaluated and the video splits (the leaderboard never puts runs of different budgets in one
        table). The preset's name is not part of it: ``quick`` and ``paper`` with ``quick``'s
        numbers are one budget, and two names would give one title to two tables."""
        return (
            self.total_steps, self.eval_every, self.eval_episodes, self.episode_steps, self.deterministic,
            self.train_split, self.test_split,
        )  # fmt: skip

    def same_numbers_as(self, other: Protocol) -> bool:
        """True when the budgets agree, whatever the presets are called."""
        return self.budget == other.budget

    @property
    def label(self) -> str:
        """A short budget label for people, e.g. ``1M steps, eval 10x1000 every 5k``, with what
        differs from the paper's evaluation (a stochastic policy, other splits): one label per budget."""
        text = f"{short_count(self.total_steps)} steps, eval {self._episodes} every {short_count(self.eval_every)}"
        if not self.deterministic:
            text += ", stochastic policy"
        if (self.train_split, self.test_split) != ("train", "test"):
            text += f", train on {self.train_split!r}, evaluate on {self.test_split!r}"
        return text

    @property
    def _episodes(self) -> str:
        """An evaluation's episodes as labels write them: ``10x1000`` (``10xenv``: the env's own length)."""
        return f"{self.eval_episodes}x{self.episode_steps if self.episode_steps else 'env'}"

    def eval_only_label(self, policy_steps: int) -> str:
        """The label of one evaluation of a saved policy, e.g. ``eval only: a policy of 50k env
        steps, eval 10x1000``: the policy's own steps, not the training budget it never ran."""
        text = f"eval only: a policy of {short_count(policy_steps)} env steps, eval {self._episodes}"
        if not self.deterministic:
            text += ", stochastic policy"
        if self.test_split != "test":
            text += f", evaluate on {self.test_split!r}"
        return text

    def eval_only_budget(self, policy_steps: int) -> tuple[Any, ...]:
        """What makes two evaluations of saved policies comparable: the policy's env steps and the
        evaluation's numbers, policy and split (no training ran under this protocol)."""
        return ("eval only", policy_steps, self.eval_episodes, self.episode_steps, self.deterministic, self.test_split)

    def to_dict(self) -> dict[str, Any]:
        return {**dataclasses.asdict(self), "default_envs": list(self.default_envs)}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Protocol:
        known = {f.name for f in dataclasses.fields(cls)}
        kwargs = {k: v for k, v in data.items() if k in known}
        envs = kwargs.get("default_envs", ())
        if not isinstance(envs, list | tuple):
            raise ValueError(f"protocol default_envs must be a list of env IDs, got {str(envs)[:40]!r}")
        kwargs["default_envs"] = tuple(envs)
        return cls(**kwargs)


def short_count(n: int) -> str:
    """1000000 -> 1M, 5000 -> 5k, 1500 -> 1.5k, 300 -> 300; exact in every digit (two budgets
    never share a label: a float's six significant digits made 123456700 and 123457000 both 123457k)."""
    for unit, suffix, step in ((1_000_000, "M", 100_000), (1_000, "k", 100)):
        if n >= unit and n % step == 0:
            whole, rest = divmod(n, unit)
            fraction = f"{rest:0{len(str(unit)) - 1}d}".rstrip("0")
            return f"{whole}.{fraction}{suffix}" if fraction else f"{whole}{suffix}"
    return str(n)


PROTOCOLS: Mapping[str, Protocol] = {
    # Section 4.1: 1M env steps, evaluate every 5k on 10 episodes of 1000 steps, 3 seeds.
    "paper": Protocol(),
    # A tenth of the budget with the paper's agents: for a GPU afternoon, not for the tables.
    "quick": Protocol(name="quick", total_steps=100_000, eval_every=10_000, eval_episodes=5),
    # Minutes on a CPU: the synthetic env, debug agents, one seed (what the README quick start runs).
    "smoke": Protocol(
        name="smoke",
        total_steps=1_000,
        eval_every=500,
        eval_episodes=2,
        episode_steps=100,
        seeds=1,
        agent_preset="debug",
        default_envs=(SMOKE_ENV,),
        # A pipeline check: enough held-out episodes for the probe to run, not to rank agents.
        probe_episodes=6,
    ),
}


def get_protocol(name: str, **overrides: Any) -> Protocol:
    """A preset by name with fields replaced by ``overrides`` (None values are ignored)."""
    if name not in PROTOCOLS:
        raise ValueError(f"unknown protocol {name!r}; choose from {', '.join(PROTOCOLS)}")
    changes = {k: v for k, v in overrides.items() if v is not None}
    return dataclasses.replace(PROTOCOLS[name], **changes)


@dataclass(frozen=True)
class Suite:
    """A named list of environments run together (one row each in the leaderboard)."""

    name: str
    """Name given to --suite."""
    env_ids: tuple[str, ...]
    """Gymnasium IDs, in the paper's row order where it has one."""
    description: str = ""
    """One line shown by --list."""


# The paper's row order (tables 1, 3, 4).
PAPER_ROW_ORDER: tuple[str, ...] = (
    "CartpoleSwingup",
    "CheetahRun",
    "BallInCupCatch",
    "FingerSpin",
    "ReacherEasy",
    "WalkerRun",
)


def _paper_dmc(variant: str) -> tuple[str, ...]:
    # Imported here so that importing the harness stays cheap and the table is the single truth.
    from noisy_control.registry import list_ids

    ids = [i for i in list_ids(tag="paper", variant=variant) if i.startswith("NoisyDMC/")]

    def order(env_id: str) -> int:
        name = env_id.split("/")[1].split("-")[0]
        return PAPER_ROW_ORDER.index(name) if name in PAPER_ROW_ORDER else len(PAPER_ROW_ORDER)

    return tuple(sorted(ids, key=order))


def suites() -> dict[str, Suite]:
    """Every suite by name, built from ``noisy_control.registry``."""
    from noisy_control.registry import DISTRACTING_VARIANTS, list_ids

    robodesk = tuple(i for i in list_ids(tag="robodesk", variant="diverse"))
    return {
        "paper-diverse": Suite("paper-diverse", _paper_dmc("diverse"), "table 1: six DMC tasks, diverse videos"),
        "paper-uniform": Suite("paper-uniform", _paper_dmc("uniform"), "table 4: six DMC tasks, one video"),
        "paper-noiseless": Suite("paper-noiseless", _paper_dmc("noiseless"), "table 3: six DMC tasks, clean"),
        **{
            f"paper-{variant}": Suite(
                f"paper-{variant}",
                _paper_dmc(variant),
                f"six DMC tasks, diverse videos and every noise axis {variant.removeprefix('distracting-')}",
            )
            for variant in DISTRACTING_VARIANTS
        },
        "robodesk": Suite("robodesk", robodesk, "RoboDesk TV-green with distractors (figure 7)"),
        "smoke": Suite("smoke", (SMOKE_ENV,), "the synthetic dot env (CPU quick start)"),
    }


def get_suite(name: str) -> Suite:
    """A suite by name, or a ValueError listing the choices."""
    table = suites()
    if name not in table:
        close = difflib.get_close_matches(name, table, n=3)
        hint = f" Did you mean {', '.join(close)}?" if close else ""
        raise ValueError(f"unknown suite {name!r}; choose from {', '.join(table)}.{hint}")
    return table[name]


def check_env_id(env_id: str) -> None:
    """Raise a ValueError listing close matches unless ``env_id`` can be made.

    Our IDs are checked against the registry table; an ID registered with Gymnasium by someone
    else, or Gymnasium's ``module:EnvId`` form (imports ``module`` first), is accepted as is.
    """
    if ":" in env_id:
        return
    from noisy_control.registry import lookup

    try:
        lookup(env_id)
    except ValueError:
        import gymnasium

        if env_id not in gymnasium.registry:
            raise
