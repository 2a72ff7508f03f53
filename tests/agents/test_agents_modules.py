"""Shapes and losses of every world-model module (fast, no training)."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch
from support.resume import assert_resume_is_exact

from agents.dreamer import DreamerConfig
from agents.kit.imagination import ActorCritic
from agents.kit.losses import compose_images, free_nats_kl, gaussian_kl, image_nll, lambda_returns
from agents.kit.networks import (
    Actor,
    ConvDecoder,
    ConvEncoder,
    PhaseTransposedConv,
    PointTransposedConv,
    ScalarHead,
    preprocess,
)
from agents.kit.replay import ReplayBuffer
from agents.kit.rssm import RSSM, Gaussian
from agents.ours import SEPARATION, OursAgent, OursConfig, OursSeparatedAgent, OursSymmetricAgent, OursWorldModel
from agents.zoo import agent_class


@pytest.mark.parametrize("size", [32, 64, 96])
def test_encoder_decoder_geometry(size: int) -> None:
    encoder = ConvEncoder(size, (8, 16, 32, 32), 128)
    images = preprocess(torch.randint(0, 256, (2, 3, size, size, 3), dtype=torch.uint8))
    assert images.shape == (2, 3, 3, size, size) and images.min() >= -0.5 and images.max() <= 0.5
    assert encoder(images).shape == (2, 3, 128)
    for depth in (4, 8):
        decoder = ConvDecoder(20, size, (32, 16, 8), depth=depth, out_channels=4, embedding_size=64)
        assert decoder(torch.zeros(2, 3, 20)).shape == (2, 3, 4, size, size)
        convs = [m for m in decoder.modules() if isinstance(m, (torch.nn.Conv2d, torch.nn.ConvTranspose2d))]
        assert len(convs) == depth


def test_paper_geometry_at_64() -> None:
    encoder = ConvEncoder(64, (32, 64, 128, 256), 1024)
    assert isinstance(encoder.project, torch.nn.Identity)  # 256 x 2 x 2 = 1024, as in Dreamer
    decoder = ConvDecoder(140, 64, (128, 64, 32), depth=4)
    kernels = [m.kernel_size[0] for m in decoder.modules() if isinstance(m, torch.nn.ConvTranspose2d)]
    assert kernels == [5, 5, 6, 6]


@pytest.mark.parametrize("kernel,stride", [(5, 2), (8, 1)])
def test_point_transposed_conv_is_the_transposed_conv(kernel: int, stride: int) -> None:
    torch.manual_seed(0)
    point = PointTransposedConv(16, 8, kernel, stride)
    plain = torch.nn.ConvTranspose2d(16, 8, kernel, stride)
    plain.load_state_dict(point.state_dict())
    x = torch.randn(5, 16, 1, 1, requires_grad=True)
    out, expected = point(x), plain(x)
    assert out.shape == expected.shape == (5, 8, kernel, kernel)
    torch.testing.assert_close(out, expected)
    grad = torch.randn_like(out)
    got = torch.autograd.grad(out, [x, point.weight, point.bias], grad)
    want = torch.autograd.grad(expected, [x, plain.weight, plain.bias], grad)
    for a, b in zip(got, want, strict=True):
        torch.testing.assert_close(a, b)
    wide = torch.randn(2, 16, 3, 3)  # not 1x1: the convolution itself
    torch.testing.assert_close(point(wide), plain(wide))
    with torch.autocast("cpu", dtype=torch.bfloat16):  # autocast treats it as the convolution
        assert point(x).dtype == plain(x).dtype == torch.bfloat16


@pytest.mark.parametrize("kernel,padding,side", [(6, 0, 30), (6, 0, 13), (5, 0, 5), (4, 1, 8), (4, 0, 7)])
def test_phase_transposed_conv_is_the_transposed_conv(kernel: int, padding: int, side: int) -> None:
    torch.manual_seed(0)
    phase = PhaseTransposedConv(6, 4, kernel, 2, padding)
    plain = torch.nn.ConvTranspose2d(6, 4, kernel, 2, padding)
    plain.load_state_dict(phase.state_dict())
    x = torch.randn(3, 6, side, side, requires_grad=True)
    out, expected = phase(x), plain(x)
    assert out.shape == expected.shape
    torch.testing.assert_close(out, expected)
    grad = torch.randn_like(out)
    got = torch.autograd.grad(out, [x, phase.weight, phase.bias], grad)
    want = torch.autograd.grad(expected, [x, plain.weight, plain.bias], grad)
    for a, b in zip(got, want, strict=True):  # sums of thousands of terms, in another order
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6 * float(b.abs().max()))
    strided = PhaseTransposedConv(6, 4, kernel, 3, padding)  # not stride 2: the deconvolution itself
    strided.load_state_dict(phase.state_dict())
    torch.testing.assert_close(strided(x), nn_transposed(plain, x, stride=3))


def nn_transposed(layer: torch.nn.ConvTranspose2d, x: torch.Tensor, stride: int) -> torch.Tensor:
    return torch.nn.functional.conv_transpose2d(x, layer.weight, layer.bias, stride, layer.padding)


def test_decoder_computes_its_k6_layers_as_phases() -> None:
    decoder = ConvDecoder(140, 64, (128, 64, 32), depth=4)
    kinds = [type(m) for m in decoder.modules() if isinstance(m, torch.nn.ConvTranspose2d)]
    assert kinds == [PointTransposedConv, torch.nn.ConvTranspose2d, PhaseTransposedConv, PhaseTransposedConv]


def test_bad_image_size() -> None:
    with pytest.raises(ValueError, match="side"):
        ConvEncoder(48, (8, 16, 32, 32), 128)


def test_rssm_prior_with_and_without_action() -> None:
    with_action = RSSM(16, 3, 12, 5, 24, condition_size=7)
    without = RSSM(16, 0, 12, 5, 24)
    state = with_action.initial(4, "cpu")
    belief = with_action.transition(state, torch.zeros(4, 3))
    assert belief.shape == (4, 12)
    prior = with_action.prior(belief)
    assert prior.mean.shape == (4, 5) and (prior.std >= 0.1).all()
    post = with_action.posterior(belief, torch.zeros(4, 16), torch.zeros(4, 7))
    assert post.rsample().shape == (4, 5)
    with pytest.raises(ValueError, match="condition"):
        with_action.posterior(belief, torch.zeros(4, 16))
    with pytest.raises(ValueError, match="action"):
        with_action.transition(state, None)
    assert without.transition(without.initial(4, "cpu"), None).shape == (4, 12)
    # The action-free prior really ignores actions: it has no input for them.
    assert without.transition_input[0].in_features == 5


def test_losses() -> None:
    g = Gaussian(torch.zeros(3, 4), torch.ones(3, 4))
    assert torch.allclose(gaussian_kl(g, g), torch.zeros(3))
    other = Gaussian(torch.ones(3, 4), torch.ones(3, 4))
    assert torch.allclose(gaussian_kl(other, g), torch.full((3,), 2.0))  # 0.5 * 4 * 1^2
    kl = torch.tensor([[0.5, 5.0]])
    assert free_nats_kl(kl, 3.0).item() == pytest.approx(4.0)  # clamped per element first
    assert image_nll(torch.zeros(1, 1, 3, 2, 2), torch.ones(1, 1, 3, 2, 2)).item() == pytest.approx(6.0)
    rewards, values = torch.ones(3, 1), torch.zeros(4, 1)
    assert torch.allclose(lambda_returns(rewards, values, 1.0, 1.0)[:, 0], torch.tensor([3.0, 2.0, 1.0]))
    assert torch.allclose(lambda_returns(rewards, torch.ones(4, 1), 0.5, 0.0)[:, 0], torch.full((3,), 1.5))


def test_mask_composition() -> None:
    s = torch.cat([torch.ones(1, 3, 2, 2), torch.full((1, 1, 2, 2), 10.0)], 1)
    z = torch.cat([-torch.ones(1, 3, 2, 2), torch.full((1, 1, 2, 2), -10.0)], 1)
    obs, _, _, mask = compose_images(s, z, "mask")
    assert torch.allclose(obs, torch.ones(1, 3, 2, 2), atol=1e-6) and mask.shape == (1, 1, 2, 2)
    obs, *_ = compose_images(s[:, :3], z[:, :3], "additive")
    assert torch.allclose(obs, torch.zeros(1, 3, 2, 2))


def test_heads_and_actor() -> None:
    actor = Actor(10, 2, 32, 2)
    features = torch.randn(5, 10)
    action = actor.act(features)
    assert action.shape == (5, 2) and action.abs().max() <= 1
    assert torch.equal(actor.act(features, True), actor.act(features, True))
    assert ScalarHead(10, 32, 2)(features).shape == (5,)


def test_world_model_loss_and_imagination_shapes() -> None:
    cfg = OursConfig.preset("debug")
    model = OursWorldModel(32, 2, cfg)
    assert model.state_decoder.depth == 8 and model.noise_decoder.depth == 4
    assert model.parts["state"].action_size == 2 and model.parts["noise"].action_size == 0
    obs = torch.randint(0, 256, (6, 3, 32, 32, 3), dtype=torch.uint8)
    is_first = torch.zeros(6, 3, dtype=torch.bool)
    is_first[0] = True
    losses, metrics, start = model.loss(obs, torch.zeros(6, 3, 2), torch.zeros(6, 3), is_first)
    assert losses["model_loss"].ndim == 0 and {"reconstruction", "reward_loss", "kl_0", "kl_1"} <= set(metrics)
    assert len(start) == 1 and start[0].belief.shape == (18, cfg.deterministic_size)
    images = model.decode(model.stack(model.observe(obs, torch.zeros(6, 3, 2), is_first)[0]))
    assert images["state"].shape == images["noise"].shape == (6, 3, 3, 32, 32)
    assert images["mask"].shape == (6, 3, 1, 32, 32)
    ac = ActorCritic(model.policy_feature_size, 2, cfg)
    features, _ = ac.imagine(model, start, 4)
    assert features.shape == (5, 18, model.parts["state"].feature_size)  # state-only features
    actor_loss, _, _ = ac.losses(model, start)
    actor_loss.backward()
    # The actor learns through the dynamics; the world model is not changed by the actor loss.
    assert all(p.grad is None for p in model.parameters())
    assert any(p.grad is not None for p in ac.actor.parameters())


def test_symmetric_switch_and_zoo() -> None:
    assert OursSymmetricAgent.config_preset("paper").resolved_noise_decoder_depth == 8
    assert OursAgent.config_preset("paper").resolved_noise_decoder_depth == 4
    assert OursAgent.config_preset("paper").resolved_noise_decoder_channels == (64, 32, 16)
    # The ablation differs from ours in the noise decoder's depth only (the paper's table 2).
    ours, symmetric = OursAgent.config_preset("paper"), OursSymmetricAgent.config_preset("paper")
    assert symmetric.resolved_noise_decoder_channels == ours.resolved_noise_decoder_channels
    differing = {f.name for f in dataclasses.fields(ours) if getattr(ours, f.name) != getattr(symmetric, f.name)}
    assert differing == {"symmetric_decoders"}
    assert agent_class("ours-symmetric") is OursSymmetricAgent
    cfg = dataclasses.replace(OursConfig.preset("debug"), symmetric_decoders=True)
    model = OursWorldModel(32, 2, cfg)
    assert model.noise_decoder.depth == 8 and model.noise_decoder.conv_layers() == 8
    with pytest.raises(ValueError, match="composition"):
        OursConfig(composition="max")


def test_separated_variant_is_ours_with_the_separation_remedies(tmp_path) -> None:
    """``ours-separated`` changes only the loss weights of SEPARATION and the free nats (equal on
    both parts), and resumes exactly (its noise optimiser and inner reward head included)."""
    for preset, free_nats in (("debug", 1.0), ("paper", 3.0)):
        ours, separated = OursAgent.config_preset(preset), OursSeparatedAgent.config_preset(preset)
        differing = {f.name for f in dataclasses.fields(ours) if getattr(ours, f.name) != getattr(separated, f.name)}
        assert differing <= {*SEPARATION, "free_nats", "free_nats_noise"}
        assert {k: getattr(separated, k) for k in SEPARATION} == SEPARATION
        assert separated.free_nats == separated.free_nats_noise == free_nats
    assert agent_class("ours-separated") is OursSeparatedAgent
    agent = assert_resume_is_exact(OursSeparatedAgent, OursSeparatedAgent.config_preset("debug"), tmp_path)
    assert set(agent.model_optimizers) == {"model", "noise"}


def test_paper_preset_matches_denoised_mdp_defaults() -> None:
    ours, dreamer = OursConfig.preset("paper"), DreamerConfig.preset("paper")
    assert (ours.deterministic_size, ours.stochastic_size) == (120, 20)
    assert (ours.batch_size, ours.sequence_length, ours.train_every, ours.train_steps) == (50, 50, 1000, 100)
    assert (ours.kl_noise_weight, ours.free_nats, ours.prefill, ours.imagination_horizon) == (0.25, 3.0, 5000, 15)
    assert (ours.model_lr, ours.actor_lr, ours.adam_eps, ours.grad_clip) == (6e-4, 8e-5, 1e-7, 100.0)
    assert ours.resolved_kl_scale(64) == 1.0 and ours.resolved_kl_scale(96) == 2.0
    assert dreamer.decoder_depth == 4
    assert OursConfig.from_dict(ours.to_dict()) == ours


def test_replay_memory_boundaries_and_ring() -> None:
    buffer = ReplayBuffer(10, (32, 32, 3), 2)
    assert buffer.bytes_per_step() <= 1.1 * 32 * 32 * 3
    for i in range(14):  # wraps: steps 4..13 are kept
        buffer.add(np.full((32, 32, 3), i, np.uint8), np.full(2, i, np.float32), float(i), i % 5 == 0)
    assert len(buffer) == 10
    batch = buffer.sample(64, 4, np.random.default_rng(0))
    assert batch["obs"].shape == (64, 4, 32, 32, 3) and batch["obs"].dtype == np.uint8
    values = batch["reward"]
    assert (np.diff(values, axis=1) == 1).all()  # consecutive, never across the write position
    assert values.min() >= 4 and values.max() <= 13
    assert batch["is_first"][:, 0].all()
    assert (batch["is_first"][:, 1:] == (values[:, 1:] % 5 == 0)).all()  # episode starts flagged
    with pytest.raises(ValueError, match="fewer"):
        ReplayBuffer(10, (2, 2, 3), 1).sample(1, 4, np.random.default_rng(0))


def test_replay_save_load(tmp_path) -> None:
    buffer = ReplayBuffer(6, (4, 4, 3), 1)
    for i in range(9):
        buffer.add(np.full((4, 4, 3), i, np.uint8), np.zeros(1, np.float32), float(i), False)
    buffer.save(tmp_path / "r.npz")
    loaded = ReplayBuffer.load(tmp_path / "r.npz")
    a = buffer.sample(8, 3, np.random.default_rng(1))
    b = loaded.sample(8, 3, np.random.default_rng(1))
    assert all(np.array_equal(a[k], b[k]) for k in a)


def test_agent_rejects_bad_observations() -> None:
    env = gym.make("NoisySynthetic/Dot-diverse-v0", size=40)
    with pytest.raises(ValueError, match="uint8"):
        OursAgent.build(env, OursConfig.preset("debug"))
