"""What the kit gives every agent: per-step discounts, the continuation head, the replay's
termination flag, pretraining and the optimiser-group checks."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch

from agents.dreamer import DreamerAgent, DreamerWorldModel
from agents.ifactor import MI_TERMS
from agents.kit.agent import _check_groups
from agents.kit.device_replay import DeviceReplayBuffer
from agents.kit.imagination import ActorCritic
from agents.kit.losses import lambda_returns, total_losses
from agents.kit.replay import ReplayBuffer
from agents.kit.world_model import LossTerm, OptimizerGroup
from agents.zoo import agent_class, world_model_agents

DEBUG = DreamerAgent.config_preset("debug")


def test_lambda_returns_take_a_discount_per_step() -> None:
    generator = torch.Generator().manual_seed(0)
    rewards, values = torch.rand(4, 3, generator=generator), torch.rand(5, 3, generator=generator)
    scalar = lambda_returns(rewards, values, 0.9, 0.95)
    assert torch.allclose(scalar, lambda_returns(rewards, values, torch.full((4, 3), 0.9), 0.95))
    # A zero discount at the step into state 2 cuts everything after it: R_1 = r_2.
    discount = torch.full((4, 3), 0.9)
    discount[1] = 0.0
    assert torch.allclose(lambda_returns(rewards, values, discount, 0.95)[1], rewards[1])


def _batch(terminal_at: int | None = None):
    obs = torch.randint(0, 256, (6, 2, 32, 32, 3), dtype=torch.uint8, generator=torch.Generator().manual_seed(0))
    is_first = torch.zeros(6, 2, dtype=torch.bool)
    is_first[0] = True
    is_terminal = torch.zeros(6, 2, dtype=torch.bool)
    if terminal_at is not None:
        is_terminal[terminal_at] = True
    return obs, torch.zeros(6, 2, 2), torch.zeros(6, 2), is_first, is_terminal


def test_continuation_head_learns_terminations_and_discounts_imagination() -> None:
    torch.manual_seed(0)
    model = DreamerWorldModel(32, 2, dataclasses.replace(DEBUG, continuation_head=True))
    assert model.continuation_head is not None
    _, alive, _ = model.loss(*_batch())
    _, dying, start = model.loss(*_batch(terminal_at=3))
    assert dying["continuation_loss"] > alive["continuation_loss"]  # the terminal step costs more
    actor_critic = ActorCritic(model.policy_feature_size, 2, model.config)
    actor_loss, value_loss, _ = actor_critic.losses(model, start)
    assert torch.isfinite(actor_loss) and torch.isfinite(value_loss)
    assert DreamerWorldModel(32, 2, DEBUG).continuation_head is None  # off by default


def test_replay_keeps_terminations_through_save_and_load(tmp_path) -> None:
    buffer = ReplayBuffer(10, (4, 4, 3), 2)
    for i in range(5):
        buffer.add(np.full((4, 4, 3), i, np.uint8), np.zeros(2, np.float32), 1.0, i == 0, i == 4)
    buffer.save(tmp_path / "replay.npz")
    loaded = ReplayBuffer.load(tmp_path / "replay.npz")
    assert loaded.is_terminal[:5].tolist() == [False, False, False, False, True]
    batch = loaded.sample(3, 5, np.random.default_rng(0))
    assert batch["is_terminal"].shape == (3, 5) and batch["is_terminal"][:, -1].all()


def test_pretrain_updates_replace_the_first_burst_only() -> None:
    cfg = dataclasses.replace(DEBUG, prefill=200, train_every=100, train_steps=2, pretrain_updates=5)
    agent = DreamerAgent.build(gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=1), cfg)
    agent.learn(200)
    assert agent.updates == 5
    agent.learn(300)
    assert agent.updates == 7


def test_every_parameter_in_exactly_one_optimiser() -> None:
    model = DreamerWorldModel(32, 2, DEBUG)
    every = tuple(model.parameters())
    _check_groups(model, [OptimizerGroup("model", every, "model_loss", 1e-3, 100.0)])
    with pytest.raises(ValueError, match="both optimiser groups"):
        _check_groups(
            model,
            [
                OptimizerGroup("a", every, "model_loss", 1e-3, 100.0),
                OptimizerGroup("b", every[:1], "model_loss", 1e-3, 100.0),
            ],
        )
    with pytest.raises(ValueError, match="in no optimiser group"):
        _check_groups(model, [OptimizerGroup("model", every[1:], "model_loss", 1e-3, 100.0)])


def test_replay_gathers_time_major_batches_contiguously() -> None:
    buffer = ReplayBuffer(100, (2, 2, 3), 2)
    for i in range(50):
        buffer.add(np.full((2, 2, 3), i, np.uint8), np.full(2, i, np.float32), float(i), i % 7 == 0, i % 9 == 0)
    batch_major = buffer.sample(4, 5, np.random.default_rng(0))
    time_major = buffer.sample(4, 5, np.random.default_rng(0), time_major=True)
    for key, value in time_major.items():
        np.testing.assert_array_equal(value, np.swapaxes(batch_major[key], 0, 1))
        assert value.flags.c_contiguous, key
    assert time_major["is_first"][0].all()


@pytest.mark.parametrize("name", world_model_agents())
def test_update_keeps_metrics_on_the_device_until_read(name: str) -> None:
    cls = agent_class(name)
    cfg = dataclasses.replace(
        cls.config_preset("debug"), prefill=40, train_every=1000, train_steps=1, pretrain_updates=0
    )
    agent = cls.build(gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=1), cfg)
    agent.learn(40)
    metrics = agent.update()
    assert metrics and all(
        isinstance(v, torch.Tensor) and v.ndim == 0 and not v.requires_grad for v in metrics.values()
    )
    read = agent.metrics()
    assert read.keys() == metrics.keys()
    assert all(isinstance(v, float) and v == pytest.approx(float(metrics[k])) for k, v in read.items())


def test_device_replay_gives_the_host_replays_batches_and_files(tmp_path) -> None:
    host, device = ReplayBuffer(40, (2, 2, 3), 2), DeviceReplayBuffer(40, (2, 2, 3), 2, "cpu")
    for i in range(55):  # past the capacity: the ring wraps
        step = (np.full((2, 2, 3), i, np.uint8), np.full(2, i, np.float32), float(i), i % 7 == 0, i % 9 == 0)
        host.add(*step)
        device.add(*step)
    assert device.bytes_per_step() == host.bytes_per_step()
    for time_major in (False, True):
        expected = host.sample(4, 5, np.random.default_rng(0), time_major=time_major)
        got = device.sample(4, 5, np.random.default_rng(0), time_major=time_major)
        for key, value in expected.items():
            assert isinstance(got[key], torch.Tensor)
            np.testing.assert_array_equal(got[key].numpy(), value, err_msg=key)
    device.save(tmp_path / "device.npz")
    host.save(tmp_path / "host.npz")
    for path in ("device.npz", "host.npz"):  # either file loads into either buffer
        again_host, again_device = ReplayBuffer.load(tmp_path / path), DeviceReplayBuffer.load(tmp_path / path)
        assert (again_host.position, again_device.position) == (host.position, host.position)
        np.testing.assert_array_equal(again_device.obs.numpy(), host.obs)
        np.testing.assert_array_equal(again_host.is_terminal, host.is_terminal)


def _dreamer_with_replay(**overrides) -> DreamerAgent:
    cfg = dataclasses.replace(DEBUG, prefill=100, train_every=1000, train_steps=1, **overrides)
    agent = DreamerAgent.build(gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=1), cfg)
    agent.learn(60)
    return agent


def test_prefetched_burst_and_device_replay_equal_serial_updates() -> None:
    serial, prefetched, on_device = (
        _dreamer_with_replay(),
        _dreamer_with_replay(),
        _dreamer_with_replay(replay_on_device=True),
    )
    assert isinstance(on_device.replay, DeviceReplayBuffer)
    torch.manual_seed(3)
    for _ in range(3):
        serial.update()
    for agent in (prefetched, on_device):
        torch.manual_seed(3)
        agent.train_burst(3)
    for agent in (prefetched, on_device):
        assert agent.updates == 3
        assert agent.rng.bit_generator.state == serial.rng.bit_generator.state  # no batch drawn beyond the burst
        for a, b in zip(serial.world_model.parameters(), agent.world_model.parameters(), strict=True):
            torch.testing.assert_close(b.detach(), a.detach(), rtol=0, atol=0)


def test_the_loss_scaffold_sums_each_optimisers_terms_in_order() -> None:
    """``total_losses``: scale * value per term into each loss it names, derived losses from others."""
    one, two, three = torch.tensor(1.0), torch.tensor(2.0), torch.tensor(4.0)
    terms = {
        "a": LossTerm(one),
        "b": LossTerm(two, 3.0, ("model_loss", "other_loss")),
        "c": LossTerm(three, -0.5, ("other_loss",)),
        "d": LossTerm(three, 10.0, ("derived_loss",)),
    }
    losses = total_losses(terms, {"derived_loss": ("model_loss", "other_loss")})
    assert {k: float(v) for k, v in losses.items()} == {
        "model_loss": 1.0 + 6.0, "other_loss": 6.0 - 2.0, "derived_loss": 7.0 + 4.0 + 40.0,
    }  # fmt: skip


@pytest.mark.parametrize("name", ["ours-separated", "tia", "ifactor", "dreamerv3"])
def test_every_agents_losses_are_the_sums_of_their_recorded_terms(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """What the scaffold promises every agent: each loss is its terms' weighted sum (a derived
    loss: the sum of its parts and its own terms), and the metrics record every loss."""
    cls = agent_class(name)
    overrides = {"mi_warmup_updates": 0} if name == "ifactor" else {}
    config = dataclasses.replace(
        cls.config_preset("debug"), prefill=100, train_every=1000, pretrain_updates=0, **overrides
    )
    agent = cls.build(gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=1), config)
    agent.learn(60)
    batch = agent.sample_batch()
    model, captured = agent.world_model, {}
    original = model.loss_terms

    def capture(observed):
        captured["terms"], extra = original(observed)
        return captured["terms"], extra

    monkeypatch.setattr(model, "loss_terms", capture)
    losses, metrics, _ = model.loss(batch["obs"], batch["action"], batch["reward"], batch["is_first"])
    terms = captured["terms"]
    assert set(losses) <= set(metrics) and "model_loss" in losses
    if name == "ifactor":
        assert {k for k in terms if k.startswith("mi_")} == {f"mi_{t[0]}" for t in MI_TERMS}
    for loss_name, total in losses.items():
        parts = model.derived_losses.get(loss_name, ())
        expected = sum(losses[p].item() for p in parts)
        expected += sum(t.scale * t.value.item() for t in terms.values() if loss_name in t.losses)
        assert total.item() == pytest.approx(expected, rel=1e-5), loss_name


@pytest.mark.parametrize("name", ["ours", "denoised-mdp", "ifactor"])
def test_parts_and_reward_heads_are_named_and_positional_checkpoints_still_load(name: str) -> None:
    """State-dict keys ``parts.<name>.`` and ``reward_head.heads.<name>.``; a checkpoint from
    before the names (``parts.0.``, ``reward_head.heads.0.``) loads into the same weights."""
    cls = agent_class(name)
    env = gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=1)
    model = cls.build(env, cls.config_preset("debug")).world_model
    keys = list(model.state_dict())
    assert {k.split(".")[1] for k in keys if k.startswith("parts.")} == set(model.part_names)
    assert {k.split(".")[2] for k in keys if k.startswith("reward_head.heads.")} == set(model.reward_head.heads)
    positions = {n: str(i) for i, n in enumerate(model.part_names)}
    heads = {n: str(i) for i, n in enumerate(model.reward_head.heads)}
    old = {}
    for key, value in model.state_dict().items():
        parts = key.split(".")
        if parts[0] == "parts":
            parts[1] = positions[parts[1]]
        elif parts[:2] == ["reward_head", "heads"]:
            parts[2] = heads[parts[2]]
        old[".".join(parts)] = value + 1.0 if value.is_floating_point() else value
    other = cls.build(env, cls.config_preset("debug")).world_model
    other.load_state_dict(old)
    for key, value in other.state_dict().items():
        if value.is_floating_point():
            torch.testing.assert_close(value, model.state_dict()[key] + 1.0)
