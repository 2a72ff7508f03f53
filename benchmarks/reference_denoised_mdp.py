"""One training update of Denoised-MDP's official code (facebookresearch/denoised_mdp), for
``benchmarks/agent_speed.py --reference-dir PATH``.

The user provides the checkout at PATH; nothing of it is vendored here. Its modules are imported
from PATH at run time, and never edited: the patches below act on the imported objects only.

What one update is. Exactly one iteration of ``ModelTrainer.train`` (main.py, lines 223-248, with
``model_every = policy_every = 1``, config.py lines 104-105):

1. ``replay_buffer.sample(batch, length)`` then ``data.to(device)`` (main.py 232-233): its own
   ``ExperienceReplay`` (memory.py 440-461) gathers windows that never cross an episode, time-major
   ``[T, B, ...]``: ``action [T, B, A]`` (float32), ``reward [T, B]`` (float32),
   ``next_observation [T, B, 3, H, W]`` (uint8 stored, turned float32 in [-0.5, 0.5] by
   ``EnvBase.uint8_image_to_float32``, envs/abc.py 81-83) and ``next_observation_nonfirststep = None``
   (its sampler never crosses a reset, memory.py 444-455);
2. ``VariationalModelLearning.train_step`` (agents/learning/model.py): world-model forward over the
   ``batch x length`` frames, observation + reward + KL losses, backward, gradient clip 100, Adam step;
3. ``DynamicsBackpropagateActorCritic.train_step`` (agents/learning/policy.py): imagination of
   ``planning_horizon`` (15) steps from every posterior state, lambda-returns, actor then value
   backward, clip and Adam step each;
4. the loss terms turned into Python floats, as its loop logs them (main.py 240-248).

The replay holds random uint8 frames and uniform actions in [-1, 1] in two DMC-length episodes
(1000 steps / action repeat 2 + the reset row = 501 rows, or ``length + 1`` if longer), written as
``append_reset`` + ``append_step`` would (first row: zero action, zero reward, non-first False).

Configurations. Both are its DMC defaults, as ``main.py`` would build them with no override:

* ``denoised_mdp``: the config classes' defaults (config.py ``Config``, the ``dynamics_backprop``
  policy learning of config.py line 50), i.e. the paper's Figure 2b variant the README (line 125)
  trains by default: x = (belief 120, state 20), y = (120, 20), z = empty (agents/denoised_mdp.py
  lines 73-77), KL alpha 1 (model.py line 97; README line 120 gives alpha = 1 for DMC's 64x64x3),
  beta_y = beta_z = 0.25 (the default; beta is picked per environment and does not change the work).
* ``dreamer``: the README's "Reproducing Dreamer" overrides (README lines 152-161): x = (200, 30),
  y = z = empty; everything else as above. Same code, its own config variant.

Shared by both (defaults): embedding 1024, transition hidden 200, reward / actor / value MLPs 400
wide, conv encoder and decoder of filter base 32, model lr 6e-4, actor and value lr 8e-5, Adam with
betas (0.9, 0.999) and eps 1e-7 (main.py 67-73, config.py 101), discount 0.99, lambda 0.95, fp32.
Batch, sequence length, image size (64 or 96, the sizes its encoder takes), action size, device
and torch threads are the caller's: the same as the agents they are compared with.
``params`` counts ``model_learning_parameters()`` (transition, reward, encoder, observation), as
main.py logs "model"; ``policy_params`` the actor plus the value model.

Imports. Its package ``__init__`` files import env, video and config machinery (gym, omegaconf,
imageio, dm_control) that one update never uses, so ``denoised_mdp`` and ``denoised_mdp.envs``
are registered as bare packages pointing at the checkout, and only ``envs/abc.py`` (the observation
preprocessing), ``memory.py`` and ``agents`` are executed. hydra, omegaconf and tensorboardX are not
needed: the attrs configs are instantiated by ``_instantiate``, a small equivalent of
``hydra.utils.instantiate`` for them (``_target_``, ``_partial_``, nested configs). They need
attrs, tqdm and opencv (cv2), imported by those modules.

Runtime patches (on the imported modules, never on files):

* ``envs/abc.py`` does ``import gym`` for ``gym.spaces.Box`` in a helper only env construction
  calls. Where ``gym`` is not already imported, ``gymnasium`` stands in under that name while that
  one module is imported, then the name is removed again (legacy gym is not needed, nor is it
  numpy-2 safe).
* ``agents/networks/transition.py`` wraps the posterior rollout and every imagination step in
  ``no_jit_fuser()``, which also reads and sets TorchScript's nvfuser switch. TorchScript has no
  nvfuser any more in the torch this project supports (>= 2.2); the calls are no-ops that print a
  C++ warning each, 3 per call, 16 calls per update. The replacement toggles the same CPU, GPU and
  TensorExpr fuser switches and skips nvfuser's.

Warm-up: two untimed updates, since TorchScript's profiling executor records the first call and
compiles the optimised graph on the second.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import importlib
import importlib.machinery
import importlib.util
import sys
import types
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import torch

DMC_EPISODE_ROWS = 1000 // 2 + 1  # DMC episode of 1000 steps at action repeat 2, plus the reset row
WARMUP_UPDATES = 2
# (x belief, x state, y belief, y state, z belief, z state) of the transition model.
LATENT_SIZES = {
    "dreamer": (200, 30, 0, 0, 0, 0),  # README "Reproducing Dreamer"
    "denoised_mdp": (120, 20, 120, 20, 0, 0),  # the defaults, Figure 2b variant
}
PIP_NAMES = {"cv2": "opencv-python-headless", "attrs": "attrs", "tqdm": "tqdm", "numpy": "numpy"}


class ReferenceImportError(ImportError):
    """The checkout at --reference-dir could not be imported; the message names the fix."""


@dataclasses.dataclass
class ReferenceUpdate:
    """One model of the reference code: ``update()`` runs one training iteration of it."""

    name: str
    update: Callable[[], dict[str, float]]
    params: int
    policy_params: int
    description: str


# -- imports ---------------------------------------------------------------------------------------
def _bare_package(name: str, directory: Path) -> types.ModuleType:
    """A package module whose submodules load from ``directory``, its ``__init__`` not executed."""
    spec = importlib.machinery.ModuleSpec(name, None, is_package=True)
    spec.submodule_search_locations = [str(directory)]
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    return module


@contextlib.contextmanager
def _gym_as_gymnasium() -> Iterator[None]:
    """``import gym`` answered by gymnasium while the block runs, unless gym is already imported."""
    if "gym" in sys.modules:
        yield
        return
    import gymnasium

    sys.modules["gym"], sys.modules["gym.spaces"] = gymnasium, gymnasium.spaces
    try:
        yield
    finally:
        del sys.modules["gym"], sys.modules["gym.spaces"]


@contextlib.contextmanager
def _no_jit_fuser() -> Iterator[None]:
    """``denoised_mdp.agents.kit.networks.utils.no_jit_fuser`` without the removed nvfuser switch."""
    c = torch._C
    old = (c._jit_can_fuse_on_cpu(), c._jit_can_fuse_on_gpu(), c._jit_texpr_fuser_enabled())
    c._jit_override_can_fuse_on_cpu(False)
    c._jit_override_can_fuse_on_gpu(False)
    c._jit_set_texpr_fuser_enabled(False)
    try:
        yield
    finally:
        c._jit_override_can_fuse_on_cpu(old[0])
        c._jit_override_can_fuse_on_gpu(old[1])
        c._jit_set_texpr_fuser_enabled(old[2])


def _check_checkout(root: Path) -> None:
    needed = ("denoised_mdp/agents/__init__.py", "denoised_mdp/memory.py", "denoised_mdp/envs/abc.py")
    missing = [p for p in needed if not (root / p).is_file()]
    if missing:
        raise ReferenceImportError(
            f"{root} is not a checkout of facebookresearch/denoised_mdp (no {missing[0]}); "
            "pass --reference-dir the folder holding its main.py"
        )
    loaded = sys.modules.get("denoised_mdp")
    here = str(root / "denoised_mdp")
    if loaded is not None and here not in list(getattr(loaded, "__path__", [])):
        raise ReferenceImportError(f"another denoised_mdp is already imported ({loaded!r}); run without it")


def import_reference(path: str | Path) -> types.SimpleNamespace:
    """The reference's modules this benchmark uses, imported from the checkout at ``path``."""
    root = Path(path).expanduser().resolve()
    _check_checkout(root)
    try:
        if "denoised_mdp" not in sys.modules:
            _bare_package("denoised_mdp", root / "denoised_mdp")
            envs = _bare_package("denoised_mdp.envs", root / "denoised_mdp" / "envs")
            with _gym_as_gymnasium():
                envs.AutoResetEnvBase = importlib.import_module("denoised_mdp.envs.abc").AutoResetEnvBase
        modules = types.SimpleNamespace(
            abc=importlib.import_module("denoised_mdp.envs.abc"),
            memory=importlib.import_module("denoised_mdp.memory"),
            agents=importlib.import_module("denoised_mdp.agents"),
            spec=importlib.import_module("denoised_mdp.agents.denoised_mdp"),
            transition=importlib.import_module("denoised_mdp.agents.kit.networks.transition"),
        )
    except ImportError as error:
        missing = getattr(error, "name", None) or "?"
        fix = f"pip install {PIP_NAMES.get(missing.split('.')[0], missing.split('.')[0])}"
        raise ReferenceImportError(f"cannot import Denoised-MDP's code from {root}: {error} (fix: {fix})") from error
    modules.transition.no_jit_fuser = _no_jit_fuser  # patch: see the module docstring
    return modules


# -- configs ---------------------------------------------------------------------------------------
def _locate(dotted: str) -> Any:
    """The object a hydra ``_target_`` names (module path, then attributes)."""
    parts = dotted.split(".")
    for split in range(len(parts) - 1, 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:split]))
        except ModuleNotFoundError:
            continue
        for attr in parts[split:]:
            obj = getattr(obj, attr)
        return obj
    raise ImportError(f"cannot locate {dotted}")


def _instantiate(config: Any) -> Any:
    """``hydra.utils.instantiate`` for its attrs configs: ``_target_`` called with the other fields
    (each instantiated first), or bound to them with ``functools.partial`` where ``_partial_``."""
    import attrs

    if not attrs.has(type(config)):
        return config
    fields = {f.name: getattr(config, f.name) for f in attrs.fields(type(config))}
    if "_target_" not in fields:
        return config  # a plain record, e.g. TransitionPartSizeSpec
    target, partial = _locate(fields.pop("_target_")), fields.pop("_partial_", False)
    kwargs = {name: _instantiate(value) for name, value in fields.items()}
    return functools.partial(target, **kwargs) if partial else target(**kwargs)


def model_config(ref: types.SimpleNamespace, name: str) -> Any:
    """``DenoisedMDP.Config`` of ``name`` (a LATENT_SIZES key): the defaults, latent sizes set."""
    config = ref.agents.DenoisedMDP.Config()
    size = ref.spec.TransitionPartSizeSpec
    xb, xs, yb, ys, zb, zs = LATENT_SIZES[name]
    config.transition.x = size(belief_size=xb, state_size=xs)
    config.transition.y = size(belief_size=yb, state_size=ys)
    config.transition.z = size(belief_size=zb, state_size=zs)
    return config


# -- data ------------------------------------------------------------------------------------------
def _storage_env(ref: types.SimpleNamespace, size: int, action_size: int) -> Any:
    """The few env attributes ExperienceReplay and the model constructors read, as a DMC env made
    for storage has them (uint8 frames, channels first), with its own observation preprocessing."""
    env_base = ref.abc.EnvBase

    class StorageEnv:
        observation_shape = (3, size, size)
        action_ndim = action_size
        action_repeat = 2
        observation_output_kind = env_base.ObsOutputKind.image_uint8
        process_observation_as_network_input = env_base.process_observation_as_network_input
        uint8_image_to_float32 = staticmethod(env_base.uint8_image_to_float32)

    return StorageEnv()


def _random_episode(rows: int, size: int, action_size: int, generator: torch.Generator) -> dict[str, torch.Tensor]:
    """One stored episode as ``append_reset`` + ``append_step`` write it: the reset row first."""
    action = torch.rand(rows, action_size, generator=generator) * 2 - 1
    reward = torch.rand(rows, generator=generator)
    nonfirst = torch.ones(rows, dtype=torch.bool)
    action[0], reward[0], nonfirst[0] = 0, 0, False
    frames = torch.randint(0, 256, (rows, 3, size, size), dtype=torch.uint8, generator=generator)
    return dict(action=action, reward=reward, next_observation_nonfirststep=nonfirst, next_observation=frames)


def filled_replay(ref: types.SimpleNamespace, env: Any, world_model: Any, length: int, seed: int) -> Any:
    """Its ExperienceReplay holding two random episodes, their background saves finished."""
    replay = ref.memory.ExperienceReplay(
        env, world_model.action_from_init_latent_state(device="cpu"), temp_save_dir=None, seed=seed
    )
    generator = torch.Generator().manual_seed(seed)
    rows = max(DMC_EPISODE_ROWS, length + 1)
    for _ in range(2):
        episode = _random_episode(rows, env.observation_shape[-1], env.action_ndim, generator)
        replay.accessor.extend(episode, continue_previous=False, complete=True)
    replay.accessor.save_all_complete_data()  # wait for its saver threads before anything is timed
    return replay


# -- the update ------------------------------------------------------------------------------------
def _adam(parameters: Any, lr: float, eps: float = 1e-7) -> torch.optim.Optimizer:
    """main.py's optimizer_ctor (Adam, betas 0.9/0.999, eps = config.py's adam_eps)."""
    return torch.optim.Adam(parameters, lr=lr, betas=(0.9, 0.999), eps=eps)


def build_reference_update(
    ref: types.SimpleNamespace,
    name: str,
    batch: int,
    length: int,
    env: Any,
    device: torch.device,
    seed: int,
    bf16: bool = False,
) -> ReferenceUpdate:
    """World model, model learning, policy learning and replay of ``name``, and its update (with
    ``bf16``, run under ``torch.autocast`` in bf16 as our agents' updates are: the code has no
    precision option of its own, so the same autocast is wrapped around it)."""
    world_model = _instantiate(model_config(ref, name))(env=env).to(device)
    model_learning = _instantiate(ref.agents.VariationalModelLearning.Config())(
        world_model=world_model, optimizer_ctor=_adam
    )
    policy_learning = _instantiate(ref.agents.DynamicsBackpropagateActorCritic.Config())(
        world_model=world_model, optimizer_ctor=_adam
    )
    replay = filled_replay(ref, env, world_model, length, seed)

    def update() -> dict[str, float]:  # main.py ModelTrainer.train, one iteration
        data = replay.sample(batch, length).to(device)
        with torch.autocast(device.type, dtype=torch.bfloat16, enabled=bf16):
            train_out, model_terms = model_learning.train_step(data, world_model, grad_update=True)
            policy_terms = policy_learning.train_step(data, train_out, world_model)
        # float() of each term as its loop logs them (detached: the same read, without torch's warning)
        return {k: float(v.detach()) for k, v in {**model_terms, **policy_terms}.items()}

    actor = sum(p.numel() for p in world_model.actor_model.parameters())
    value = sum(p.numel() for p in policy_learning.parameters())
    xb, xs, yb, ys, _, _ = LATENT_SIZES[name]
    return ReferenceUpdate(
        name=name,
        update=update,
        params=sum(p.numel() for p in world_model.model_learning_parameters()),
        policy_params=actor + value,
        description=f"x {xb}/{xs}, y {yb}/{ys}, horizon {policy_learning.planning_horizon}",
    )


def check_reference(path: str | Path, size: int) -> None:
    """Raise ReferenceImportError or ValueError now if ``build_reference_updates`` would fail to
    import the checkout or to build for ``size``x``size`` images."""
    if size not in (64, 96):
        raise ValueError(f"Denoised-MDP's encoder takes 64x64 or 96x96 images, not {size}x{size}")
    import_reference(path)


def build_reference_updates(
    path: str | Path,
    batch: int,
    length: int,
    size: int,
    action_size: int,
    device: torch.device | str,
    bf16: bool = False,
) -> dict[str, ReferenceUpdate]:
    """Its Dreamer and its DenoisedMDP at the DMC defaults, each warmed up (see the module
    docstring), under bf16 autocast with ``bf16``; the torch thread count is left as it was found."""
    check_reference(path, size)
    threads = torch.get_num_threads()
    ref = import_reference(path)
    env = _storage_env(ref, size, action_size)
    device = torch.device(device)
    updates = {
        name: build_reference_update(ref, name, batch, length, env, device, seed, bf16)
        for seed, name in enumerate(LATENT_SIZES)
    }
    torch.set_num_threads(threads)  # its replay's saver threads set theirs to 1
    for reference in updates.values():
        for _ in range(WARMUP_UPDATES):
            reference.update()
    return updates
