"""The shared base of every world-model agent: training loop, predict, save/load.

Subclasses give only ``config_class``, ``agent_name`` and ``world_model_class`` (and, where
their papers differ, ``build_actor_critic``). Env steps count decisions x
action repeat (``env.unwrapped.action_repeat`` if present, else 1), as in the paper.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from contextlib import nullcontext
from pathlib import Path
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
import torch
from torch.profiler import record_function

from agents.base import STEP_EXTRA_BYTES, EpisodeEndCallback, EvalCallback, Memory, training_episode_seed
from agents.kit.config import WorldModelConfig
from agents.kit.device_replay import DeviceReplayBuffer
from agents.kit.host_memory import keep_freed_memory
from agents.kit.imagination import ActorCritic
from agents.kit.losses import Losses
from agents.kit.networks import SUPPORTED_SIZES
from agents.kit.replay import ReplayBuffer
from agents.kit.rssm import LatentState
from agents.kit.world_model import OptimizerGroup, WorldModel
from noisy_control.conventions import action_repeat_of
from noisy_control.fileio import atomic_write, atomic_write_json, check_regular_file, read_json
from noisy_control.registry import lookup

# agent_config.json, not config.json: a checkpoint lives inside a run directory that has its own.
CHECKPOINT_FILES = ("agent.pt", "replay.npz", "agent_config.json", "state.json")


def _check_spaces(env: gym.Env) -> tuple[int, gym.spaces.Box]:
    obs_space, act_space = env.observation_space, env.action_space
    shape = getattr(obs_space, "shape", None)
    if not (
        isinstance(obs_space, gym.spaces.Box)
        and obs_space.dtype == np.uint8
        and shape is not None
        and len(shape) == 3
        and shape[2] == 3
        and shape[0] == shape[1]
        and shape[0] in SUPPORTED_SIZES
    ):
        raise ValueError(
            f"world-model agents need HxWx3 uint8 Box observations with H = W in {SUPPORTED_SIZES} "
            f"(got {obs_space}); resize or wrap the env"
        )  # fmt: skip
    if not (
        isinstance(act_space, gym.spaces.Box)
        and len(act_space.shape) == 1
        and np.all(np.isfinite(act_space.low))
        and np.all(np.isfinite(act_space.high))
    ):
        raise ValueError(f"world-model agents need a bounded 1-D Box action space (got {act_space})")
    return int(shape[0]), act_space


def _check_groups(model: torch.nn.Module, groups: list[OptimizerGroup]) -> None:
    """Every parameter of the world model in exactly one optimiser (none trained twice or never)."""
    owners: dict[int, str] = {}
    for group in groups:
        for p in group.parameters:
            if id(p) in owners:
                raise ValueError(f"a parameter is in both optimiser groups {owners[id(p)]!r} and {group.name!r}")
            owners[id(p)] = group.name
    missing = [name for name, p in model.named_parameters() if id(p) not in owners]
    if missing:
        raise ValueError(f"world-model parameters in no optimiser group: {missing[:3]}")


def _whole(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


# The phases of an update, as torch.profiler ranges (``benchmarks/agent_speed.py --phases`` reads
# them; a range costs microseconds when no profiler runs).
UPDATE_PHASES = (
    "update/sample_batch",
    "update/world_model_forward",
    "update/world_model_backward_and_step",
    "update/actor_critic",
)


def compile_steps(model: WorldModel) -> None:
    """Replace the model's per-step methods (``step``: one filtering step of every part,
    ``imagine_step``: one prior step of the policy parts) by ``torch.compile``d versions on this
    instance. They run once per time step in Python loops, so fusing each one's small kernels is
    where compilation pays; the conv encoder and decoders run once per batch and stay eager."""
    model.step = torch.compile(model.step)
    model.imagine_step = torch.compile(model.imagine_step)


class WorldModelAgent:
    """Dreamer-style agent: random prefill, then act/learn; ``update`` = one world-model step plus
    one actor-critic step on imagined trajectories of the policy part."""

    config_class: ClassVar[type[WorldModelConfig]] = WorldModelConfig
    agent_name: ClassVar[str] = "world-model"
    world_model_class: ClassVar[type[WorldModel] | None] = None

    # -- construction -------------------------------------------------------------------------
    @classmethod
    def config_preset(cls, name: str) -> WorldModelConfig:
        """The frozen config of preset ``name`` ('paper' or 'debug')."""
        return cls.config_class.preset(name)

    @classmethod
    def build_world_model(cls, image_size: int, action_size: int, config: Any) -> WorldModel:
        """The agent's world model (``world_model_class`` built on the config)."""
        if cls.world_model_class is None:
            raise NotImplementedError(f"{cls.__name__} names no world_model_class")
        return cls.world_model_class(image_size, action_size, config)

    @classmethod
    def build_actor_critic(cls, feature_size: int, action_size: int, config: Any) -> ActorCritic:
        """The actor and critic on the policy parts' features (Dreamer v1's by default)."""
        return ActorCritic(feature_size, action_size, config)

    @classmethod
    def memory_needed(cls, config: WorldModelConfig, observation_shape: tuple[int, ...], decisions: int) -> Memory:
        """What a run of ``decisions`` training decisions holds: the replay ring, which numpy
        reserves whole (``replay_capacity`` steps) and fills a step per decision."""
        per_step = int(np.prod(observation_shape)) + STEP_EXTRA_BYTES
        where = "device" if config.replay_on_device else "host"
        return Memory(
            "replay_capacity", config.replay_capacity * per_step,
            min(config.replay_capacity, decisions) * per_step, where,
        )  # fmt: skip

    @classmethod
    def build(cls, env: gym.Env, config: WorldModelConfig | None = None) -> WorldModelAgent:
        return cls(env, config if config is not None else cls.config_preset("paper"))

    def __init__(self, env: gym.Env, config: WorldModelConfig) -> None:
        if not isinstance(config, self.config_class):
            raise ValueError(
                f"{type(self).__name__} needs a {self.config_class.__name__} (got {type(config).__name__})"
            )
        image_size, act_space = _check_spaces(env)
        self.env = env
        self.config = config
        self.device = resolve_device(config.device)
        if self.device.type == "cpu":
            keep_freed_memory()  # an update's large tensors reuse mapped pages (agents.kit.host_memory)
        self.use_bf16 = config.precision == "bf16" or (config.precision == "auto" and self.device.type == "cuda")
        self.action_low = act_space.low.astype(np.float32)
        self.action_high = act_space.high.astype(np.float32)
        action_size = int(act_space.shape[0])
        self.action_repeat = action_repeat_of(env)
        spec = getattr(env, "spec", None)
        self.env_id = spec.id if spec is not None else None
        self.env_kwargs = dict(spec.kwargs) if spec is not None else {}
        torch.manual_seed(config.seed)
        self.world_model = self.build_world_model(image_size, action_size, config).to(self.device)
        self.actor_critic = self.build_actor_critic(self.world_model.policy_feature_size, action_size, config)
        self.actor_critic = self.actor_critic.to(self.device)
        if config.compile:
            compile_steps(self.world_model)
        adam = dict(eps=config.adam_eps)
        self.model_groups = self.world_model.optimizer_groups()
        inner = self.world_model.inner_groups()
        _check_groups(self.world_model, [*self.model_groups, *inner])
        self.model_optimizers = {g.name: torch.optim.Adam(g.parameters, lr=g.lr, **adam) for g in self.model_groups}
        self.world_model.inner_optimizers = {g.name: torch.optim.Adam(g.parameters, lr=g.lr, **adam) for g in inner}
        policy_eps = dict(eps=config.adam_eps if config.policy_adam_eps is None else config.policy_adam_eps)
        self.policy_grad_clip = config.grad_clip if config.policy_grad_clip is None else config.policy_grad_clip
        self.actor_optimizer = torch.optim.Adam(self.actor_critic.actor.parameters(), lr=config.actor_lr, **policy_eps)
        self.value_optimizer = torch.optim.Adam(self.actor_critic.value.parameters(), lr=config.value_lr, **policy_eps)
        shape = env.observation_space.shape
        self.replay = (
            DeviceReplayBuffer(config.replay_capacity, shape, action_size, self.device)
            if config.replay_on_device
            else ReplayBuffer(config.replay_capacity, shape, action_size)
        )
        self.rng = np.random.default_rng(np.random.SeedSequence([config.seed, 1]))
        self.env_steps = 0
        self.episodes = 0
        self.updates = 0
        self.next_train = config.prefill
        self._metrics: dict[str, torch.Tensor] = {}
        self._obs: np.ndarray | None = None  # current observation while learning; None = reset
        self._act_state: Any = None

    def _autocast(self) -> Any:
        return torch.autocast(self.device.type, dtype=torch.bfloat16) if self.use_bf16 else nullcontext()

    def _to_env(self, action: np.ndarray) -> np.ndarray:
        """Model actions in [-1, 1] -> the env's bounds."""
        return self.action_low + (action + 1.0) * 0.5 * (self.action_high - self.action_low)

    # -- acting -------------------------------------------------------------------------------
    def predict(
        self, observation: np.ndarray, state: Any | None = None,
        episode_start: np.ndarray | None = None, deterministic: bool = False,
    ) -> tuple[np.ndarray, Any]:  # fmt: skip
        """SB3-style: obs (H, W, 3) or (N, H, W, 3) uint8 -> (action (A,) or (N, A), state).

        ``state`` is the recurrent state (a tuple of tensors on the agent's device, or arrays);
        ``episode_start`` (N,) resets it.
        ``deterministic`` uses posterior means and the actor's mode (tanh of the mean).
        """
        obs = np.asarray(observation)
        single = obs.ndim == 3
        obs = obs[None] if single else obs
        n = obs.shape[0]
        if state is None:
            latents = self.world_model.initial(n, self.device)
            prev_action = torch.zeros(n, len(self.action_low), device=self.device)
            starts = np.ones(n, bool) if episode_start is None else np.asarray(episode_start, bool).reshape(n)
        else:
            arrays = [torch.as_tensor(a, device=self.device) for a in state]
            latents = tuple(LatentState(arrays[2 * i], arrays[2 * i + 1]) for i in range(len(arrays) // 2))
            prev_action = arrays[-1]
            starts = np.zeros(n, bool) if episode_start is None else np.asarray(episode_start, bool).reshape(n)
        with torch.no_grad(), self._autocast():
            latents, _ = self.world_model.filter_step(
                latents, prev_action, torch.as_tensor(obs, device=self.device),
                torch.as_tensor(starts, device=self.device), sample=not deterministic,
            )  # fmt: skip
            features = self.world_model.policy_features(self.world_model.select_policy(latents))
            action = self.actor_critic.actor.act(features, deterministic).float()
        # The state stays on the device: the next call feeds it back without a host round trip.
        new_state = (*(t.float() for lat in latents for t in lat), action)
        out = self._to_env(action.cpu().numpy()).astype(np.float32)
        return (out[0] if single else out), new_state

    # -- learning -----------------------------------------------------------------------------
    def learn(
        self,
        total_env_steps: int,
        callback: EvalCallback | None = None,
        eval_every: int = 5000,
        *,
        on_episode_end: EpisodeEndCallback | None = None,
    ) -> None:
        """Train until ``env_steps >= total_env_steps``; call ``callback(env_steps, self)`` each time
        ``env_steps`` reaches a multiple of ``eval_every`` and ``on_episode_end(env_steps, self)``
        after each training episode ends (a False return of either stops training)."""
        if eval_every <= 0:
            raise ValueError(f"eval_every must be positive (got {eval_every})")
        cfg = self.config
        action_size = len(self.action_low)
        next_eval = (self.env_steps // eval_every + 1) * eval_every
        while self.env_steps < total_env_steps:
            if self._obs is None:
                self._obs, _ = self.env.reset(seed=training_episode_seed(self.config.seed, self.episodes))
                self.replay.add(self._obs, np.zeros(action_size, np.float32), 0.0, True)
                self._act_state, episode_start = None, True
            else:
                episode_start = False
            if self.env_steps < cfg.prefill:
                action = self.rng.uniform(-1.0, 1.0, action_size).astype(np.float32)
            else:
                _, self._act_state = self.predict(self._obs, self._act_state, np.array([episode_start]))
                action = self._act_state[-1][0].cpu().numpy()
                noise = self.rng.normal(0.0, cfg.exploration_noise, action_size)
                action = np.clip(action + noise, -1.0, 1.0).astype(np.float32)
                taken = torch.from_numpy(action[None]).to(self.device)  # the action really taken
                self._act_state = (*self._act_state[:-1], taken)
            obs, reward, terminated, truncated, _ = self.env.step(self._to_env(action))
            self.env_steps += self.action_repeat
            self.replay.add(obs, action, float(reward), False, bool(terminated))
            if terminated or truncated:
                self._obs, self.episodes = None, self.episodes + 1
            else:
                self._obs = obs
            if self.env_steps >= self.next_train and len(self.replay) >= cfg.sequence_length:
                first = self.updates == 0 and cfg.pretrain_updates > 0
                self.train_burst(cfg.pretrain_updates if first else cfg.train_steps)
                while self.next_train <= self.env_steps:
                    self.next_train += cfg.train_every
            if self.env_steps >= next_eval:
                while next_eval <= self.env_steps:
                    next_eval += eval_every
                if callback is not None and callback(self.env_steps, self) is False:
                    return
            if self._obs is None and on_episode_end is not None and on_episode_end(self.env_steps, self) is False:
                return

    def train_burst(self, updates: int) -> None:
        """``updates`` updates, each next batch gathered (and copied to the device) by a worker
        thread while the current update computes. Batches are drawn in the serial order and none
        beyond the burst, so the generator's state after a burst is the serial loop's."""
        if updates <= 0:
            return
        with ThreadPoolExecutor(1, thread_name_prefix="replay-prefetch") as pool:
            pending = pool.submit(self.sample_batch)
            for i in range(updates):
                batch = pending.result()
                if i + 1 < updates:
                    pending = pool.submit(self.sample_batch)
                self.update(batch)

    def sample_batch(self) -> dict[str, torch.Tensor]:
        """A replay batch as time-major tensors (T, B, ...) on the device."""
        batch = self.replay.sample(self.config.batch_size, self.config.sequence_length, self.rng, time_major=True)
        if isinstance(self.replay, DeviceReplayBuffer):
            return batch
        if self.device.type != "cuda":
            return {k: torch.from_numpy(v) for k, v in batch.items()}
        # Pinned host memory lets the copy to the GPU run asynchronously.
        return {k: torch.from_numpy(v).pin_memory().to(self.device, non_blocking=True) for k, v in batch.items()}

    def update(self, batch: dict[str, torch.Tensor] | None = None) -> dict[str, torch.Tensor]:
        """One world-model update and one actor-critic update on ``batch`` (default: a new
        ``sample_batch()``); returns the metrics as 0-d tensors on the device (no host sync:
        ``metrics()`` reads them when asked)."""
        with record_function(UPDATE_PHASES[0]):
            batch = self.sample_batch() if batch is None else batch
        with record_function(UPDATE_PHASES[1]), self._autocast():
            losses, metrics, start = self.world_model.loss(
                batch["obs"], batch["action"], batch["reward"], batch["is_first"], batch["is_terminal"]
            )
        with record_function(UPDATE_PHASES[2]):
            self._step_model(losses)
        with record_function(UPDATE_PHASES[3]):
            with self._autocast():
                actor_loss, value_loss, ac_metrics = self.actor_critic.losses(self.world_model, start)
            self.actor_optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            torch.nn.utils.clip_grad_norm_(self.actor_critic.actor.parameters(), self.policy_grad_clip)
            self.actor_optimizer.step()
            self.value_optimizer.zero_grad(set_to_none=True)
            value_loss.backward()
            torch.nn.utils.clip_grad_norm_(self.actor_critic.value.parameters(), self.policy_grad_clip)
            self.value_optimizer.step()
        self.actor_critic.after_update()
        self.updates += 1
        self._metrics = {**metrics, **ac_metrics}
        return self._metrics

    def _step_model(self, losses: dict[str, torch.Tensor]) -> None:
        """One step of every world-model optimiser, each on the gradient of its own loss."""
        for optimizer in self.model_optimizers.values():
            optimizer.zero_grad(set_to_none=True)
        if len(self.model_groups) == 1:
            losses[self.model_groups[0].loss].backward()
        elif isinstance(losses, Losses):
            self._step_by_classes(losses)
        else:
            for i, group in enumerate(self.model_groups):
                last = i == len(self.model_groups) - 1
                grads = torch.autograd.grad(
                    losses[group.loss], group.parameters, retain_graph=not last, allow_unused=True
                )
                for p, g in zip(group.parameters, grads, strict=True):
                    p.grad = g
        for group in self.model_groups:
            torch.nn.utils.clip_grad_norm_(group.parameters, group.grad_clip)
            self.model_optimizers[group.name].step()

    def _step_by_classes(self, losses: Losses) -> None:
        """Each group's gradient of its own loss, one backward pass per class of terms that the
        groups' losses count alike (``Losses.gradient_classes``): the same sums as one pass per
        group, but a term several groups share (TIA's joint reconstruction, ``ours``'s with
        the adversarial noise loss) is differentiated through the decoders once."""
        classes = losses.gradient_classes(tuple(group.loss for group in self.model_groups))
        for i, (value, counts) in enumerate(classes):
            groups = [group for group in self.model_groups if group.loss in counts]
            parameters = [p for group in groups for p in group.parameters]
            grads = torch.autograd.grad(value, parameters, retain_graph=i < len(classes) - 1, allow_unused=True)
            scales = [counts[group.loss] for group in groups for _ in group.parameters]
            for p, g, scale in zip(parameters, grads, scales, strict=True):
                if g is None:
                    continue
                g = g if scale == 1 else g * scale
                p.grad = g if p.grad is None else p.grad + g

    def metrics(self) -> dict[str, float]:
        """The last update's metrics as plain floats ({} before the first update), read from the
        device in one copy."""
        if not self._metrics:
            return {}
        values = torch.stack([value.reshape(()).to(self.device) for value in self._metrics.values()]).tolist()
        return dict(zip(self._metrics, values, strict=True))

    # -- persistence --------------------------------------------------------------------------
    def save(self, path: str | Path) -> None:
        """Write agent.pt (weights, optimisers, torch RNG), replay.npz, agent_config.json, state.json."""
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        tensors = {
            "world_model": self.world_model.state_dict(),
            "actor_critic": self.actor_critic.state_dict(),
            "model_optimizers": {name: opt.state_dict() for name, opt in self.model_optimizers.items()},
            "inner_optimizers": {name: opt.state_dict() for name, opt in self.world_model.inner_optimizers.items()},
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "value_optimizer": self.value_optimizer.state_dict(),
            "torch_rng": torch.get_rng_state(),
        }
        if torch.cuda.is_available():
            tensors["cuda_rng"] = torch.cuda.get_rng_state_all()
        # Each file is written under a temporary name and renamed, state.json last: a kill mid-save
        # leaves the previous complete checkpoint (or none), never a torn file.
        atomic_write(path / "agent.pt", lambda stream: torch.save(tensors, stream))
        atomic_write(path / "replay.npz", self.replay.save)
        meta = {
            "agent_name": self.agent_name,
            "config": self.config.to_dict(),
            "env_id": self.env_id,
            "env_kwargs": self.env_kwargs,
            "action_repeat": self.action_repeat,
        }
        atomic_write_json(path / "agent_config.json", meta)
        state = {
            "env_steps": self.env_steps, "episodes": self.episodes, "updates": self.updates,
            "next_train": self.next_train, "in_episode": self._obs is not None,
            "numpy_rng": self.rng.bit_generator.state,
        }  # fmt: skip
        atomic_write_json(path / "state.json", state)

    @classmethod
    def load(cls, path: str | Path, env: gym.Env | None = None) -> WorldModelAgent:
        """Rebuild from ``save``'s directory; with env None the env is made from the saved ID/kwargs.

        An episode in progress at save time is not resumed: the next ``learn`` starts a new one.
        """
        path = Path(path)
        meta = read_json(path / "agent_config.json")
        if not isinstance(meta, dict) or not isinstance(meta.get("config"), dict):
            raise ValueError(
                f"{path / 'agent_config.json'}: not what an agent's save() writes (no 'config' object); "
                "pass the folder a world-model agent's save() wrote, such as a run's checkpoints/step_N/agent"
            )
        if not isinstance(meta.get("env_kwargs", {}), dict):
            raise ValueError(f"{path / 'agent_config.json'}: env_kwargs is not an object")
        config = cls.config_class.from_dict(meta["config"])
        if env is None:
            env_id = meta.get("env_id")
            if not isinstance(env_id, str):
                raise ValueError(f"{path} has no env id (the agent was built on an unregistered env); pass env")
            lookup(env_id)  # only this package's IDs: a "module:Name" ID would import that module
            env = gym.make(env_id, **meta.get("env_kwargs", {}))
        agent = cls(env, config)
        check_regular_file(path / "agent.pt", max_bytes=None)  # a FIFO there would block the load
        try:
            tensors = torch.load(path / "agent.pt", map_location=agent.device, weights_only=True)
        except (RuntimeError, EOFError, OSError) as error:  # truncated or not torch's format
            first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
            raise ValueError(f"{path / 'agent.pt'}: not readable as saved weights ({first})") from None
        try:
            agent.world_model.load_state_dict(tensors["world_model"])
            agent.actor_critic.load_state_dict(tensors["actor_critic"])
        except (RuntimeError, KeyError, TypeError) as error:  # torch lists every mismatched tensor
            saved_env = meta.get("env_id")
            first = str(error).strip().splitlines()[-1].strip() if str(error).strip() else type(error).__name__
            raise ValueError(
                f"{path}: the saved networks (trained on {saved_env}) do not fit this env and config ({first})"
            ) from None
        for name, optimizer in agent.model_optimizers.items():
            optimizer.load_state_dict(tensors["model_optimizers"][name])
        for name, optimizer in agent.world_model.inner_optimizers.items():
            optimizer.load_state_dict(tensors["inner_optimizers"][name])
        agent.actor_optimizer.load_state_dict(tensors["actor_optimizer"])
        agent.value_optimizer.load_state_dict(tensors["value_optimizer"])
        torch.set_rng_state(tensors["torch_rng"].cpu())
        if "cuda_rng" in tensors and torch.cuda.is_available():
            torch.cuda.set_rng_state_all([t.cpu() for t in tensors["cuda_rng"]])
        replay = path / "replay.npz"
        agent.replay = (
            DeviceReplayBuffer.load(replay, device=agent.device)
            if config.replay_on_device
            else ReplayBuffer.load(replay)
        )
        state = read_json(path / "state.json")
        counters = ("env_steps", "updates", "episodes", "next_train")
        readable = isinstance(state, dict) and all(_whole(state.get(key)) for key in counters)
        if (
            not readable
            or not isinstance(state.get("in_episode"), bool)
            or not isinstance(state.get("numpy_rng"), dict)
        ):
            raise ValueError(
                f"{path / 'state.json'}: not what an agent's save() writes "
                f"(whole numbers {', '.join(counters)}, in_episode, numpy_rng)"
            )
        agent.env_steps, agent.updates = int(state["env_steps"]), int(state["updates"])
        agent.episodes = int(state["episodes"]) + int(state["in_episode"])
        agent.next_train = int(state["next_train"])
        agent.rng.bit_generator.state = state["numpy_rng"]
        return agent
