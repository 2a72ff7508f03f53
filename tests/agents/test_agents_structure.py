"""Tests that catch the classic mistakes of a disentangling world model (they fail on each one)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch
from torch.distributions import Normal, kl_divergence

from agents.kit.imagination import ActorCritic
from agents.kit.losses import cross_correlation, gaussian_kl
from agents.kit.networks import ConvDecoder, refinement_stages
from agents.kit.rssm import Gaussian
from agents.ours import OursConfig, OursWorldModel

# s and z of different sizes, so that a reward head or an imagination fed z fails the shapes.
CONFIG = dataclasses.replace(
    OursConfig.preset("debug"), deterministic_size=24, stochastic_size=6, noise_deterministic_size=20,
    noise_stochastic_size=4, device="cpu",
)  # fmt: skip


@pytest.fixture
def model() -> OursWorldModel:
    torch.manual_seed(0)
    return OursWorldModel(32, 2, CONFIG)


def _batch(t: int = 5, b: int = 3) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    generator = torch.Generator().manual_seed(1)
    obs = torch.randint(0, 256, (t, b, 32, 32, 3), dtype=torch.uint8, generator=generator)
    actions = torch.rand(t, b, 2, generator=generator) * 2 - 1
    is_first = torch.zeros(t, b, dtype=torch.bool)
    is_first[0] = True
    return obs, actions, torch.rand(t, b, generator=generator), is_first


def test_kl_matches_torch_distributions_with_unequal_stds() -> None:
    generator = torch.Generator().manual_seed(0)
    q = Gaussian(torch.randn(4, 7, generator=generator), torch.rand(4, 7, generator=generator) + 0.1)
    p = Gaussian(torch.randn(4, 7, generator=generator), torch.rand(4, 7, generator=generator) * 3 + 0.2)
    expected = kl_divergence(Normal(q.mean, q.std), Normal(p.mean, p.std)).sum(-1)
    torch.testing.assert_close(gaussian_kl(q, p), expected)
    swapped = kl_divergence(Normal(p.mean, p.std), Normal(q.mean, q.std)).sum(-1)
    assert not torch.allclose(gaussian_kl(q, p), swapped)  # so a swapped argument order is caught


def test_reward_prediction_has_no_gradient_to_any_z_tensor(model: OursWorldModel) -> None:
    """The reward head reads s only: its prediction has no gradient path to the z latents the
    model holds beside s. (Its gradient does reach z's network through s's posterior, which
    Eq. 3 conditions on z_t; that is the structure, not a leak.)"""
    obs, actions, _, is_first = _batch()
    latents, _, _ = model.observe(obs, actions, is_first)
    stacked = model.stack(latents)
    z_tensors = [stacked[1].belief, stacked[1].stochastic]
    assert model.reward_parts == ("state",) and list(model.reward_head.heads) == ["state"]
    grads = torch.autograd.grad(model.predict_reward(stacked).sum(), z_tensors, allow_unused=True)
    assert all(g is None for g in grads)


def test_imagination_touches_only_the_state_rssm(model: OursWorldModel) -> None:
    obs, actions, rewards, is_first = _batch()
    _, _, start = model.loss(obs, actions, rewards, is_first)
    actor_critic = ActorCritic(model.policy_feature_size, 2, CONFIG)
    calls = []
    # Hooks on the noise RSSM's layers (its own methods are called directly, not through forward).
    handles = [m.register_forward_hook(lambda *args: calls.append(1)) for m in model.parts["noise"].modules()]
    features, _ = actor_critic.imagine(model, start, 4)
    for handle in handles:
        handle.remove()
    assert features.shape[-1] == CONFIG.deterministic_size + CONFIG.stochastic_size and not calls


def _step(model: OursWorldModel, latents, action, embedding):
    torch.manual_seed(5)
    return model.step(latents, action, embedding, sample=False)


def test_eq3_dependencies_by_perturbation(model: OursWorldModel) -> None:
    """s's posterior changes with z_t; z's posterior changes with the state belief (s_{t-1},
    a_{t-1}); z's prior ignores the action, s's prior does not."""
    latents = model.initial(3, "cpu")
    generator = torch.Generator().manual_seed(2)
    latents = tuple(type(lat)(torch.randn(lat.belief.shape, generator=generator),
                              torch.randn(lat.stochastic.shape, generator=generator)) for lat in latents)  # fmt: skip
    action = torch.rand(3, 2, generator=generator)
    embedding = torch.randn(3, CONFIG.embedding_size, generator=generator)
    with torch.no_grad():
        _, priors, posts = _step(model, latents, action, embedding)
        _, priors_a, posts_a = _step(model, latents, -action, embedding)
        assert torch.allclose(priors[1].mean, priors_a[1].mean)  # z's prior: no action
        assert not torch.allclose(priors[0].mean, priors_a[0].mean)  # s's prior: the action
        assert not torch.allclose(posts[1].mean, posts_a[1].mean)  # z's posterior: via h^s_t
        state_rssm = model.parts["state"]
        belief = state_rssm.transition(latents[0], action)
        z_t = posts[1].mean
        base = state_rssm.posterior(belief, embedding, condition=z_t).mean
        moved = state_rssm.posterior(belief, embedding, condition=z_t + 1.0).mean
        assert not torch.allclose(base, moved)  # s's posterior: z_t


def _random_latents(model: OursWorldModel, generator: torch.Generator):
    return tuple(type(lat)(torch.randn(lat.belief.shape, generator=generator),
                           torch.randn(lat.stochastic.shape, generator=generator))
                 for lat in model.initial(3, "cpu"))  # fmt: skip


def test_tias_switches_change_exactly_their_dependencies() -> None:
    """With TIA's encoder per part, action-conditioned noise prior and independent posteriors,
    z's prior follows the action; z's posterior ignores s (its latents and the action, which
    reach it only through h^s_t) and the state's half of the embedding; s's posterior ignores z."""
    torch.manual_seed(0)
    config = dataclasses.replace(CONFIG, encoder_per_part=True, noise_prior_action=True, posterior="independent")
    model = OursWorldModel(32, 2, config)
    generator = torch.Generator().manual_seed(2)
    latents = _random_latents(model, generator)
    action = torch.rand(3, 2, generator=generator)
    obs = torch.randint(0, 256, (3, 32, 32, 3), dtype=torch.uint8, generator=generator)
    from agents.kit.networks import preprocess

    embedding = model.encoder(preprocess(obs))
    assert embedding.shape == (3, 2 * config.embedding_size)
    size = config.embedding_size
    with torch.no_grad():
        _, priors, posts = _step(model, latents, action, embedding)
        _, priors_a, _ = _step(model, latents, -action, embedding)
        assert not torch.allclose(priors[1].mean, priors_a[1].mean)  # z's prior: the action
        moved_s = (type(latents[0])(latents[0].belief + 1.0, latents[0].stochastic + 1.0), latents[1])
        _, _, posts_s = _step(model, moved_s, action, embedding)
        assert torch.allclose(posts[1].mean, posts_s[1].mean)  # z's posterior: not s
        assert not torch.allclose(posts[0].mean, posts_s[0].mean)
        moved_z = (latents[0], type(latents[1])(latents[1].belief, latents[1].stochastic + 1.0))
        _, _, posts_z = _step(model, moved_z, action, embedding)
        assert torch.allclose(posts[0].mean, posts_z[0].mean)  # s's posterior: not z
        state_half = embedding.clone()
        state_half[:, :size] += 1.0
        _, _, posts_e = _step(model, latents, action, state_half)
        assert torch.allclose(posts[1].mean, posts_e[1].mean)  # z reads its own encoder's half
        assert not torch.allclose(posts[0].mean, posts_e[0].mean)


def test_decoder_depth_is_spread_over_the_resolutions() -> None:
    assert refinement_stages(8) == [2, 1, 1] and refinement_stages(4) == [0, 0, 0]
    decoder = ConvDecoder(10, 64, (32, 16, 8), depth=8)
    assert decoder.conv_layers() == 8
    resolutions = []
    x = decoder.linear(torch.zeros(1, 10)).reshape(1, -1, 1, 1)
    for layer in decoder.deconvs:
        x = layer(x)
        if type(layer).__name__ == "_Refine":
            resolutions.append(x.shape[-1])
    assert resolutions == [5, 5, 13, 30]  # after each inner up-sampling stage
    assert isinstance(decoder.linear[1], torch.nn.ReLU)  # Denoised-MDP's activation after the linear layer


def test_cross_correlation_is_zero_for_independent_and_one_for_copies() -> None:
    generator = torch.Generator().manual_seed(0)
    a, b = torch.randn(4000, 3, generator=generator), torch.randn(4000, 2, generator=generator)
    assert float(cross_correlation(a, b)) < 0.01
    assert np.isclose(float(cross_correlation(a[:, :1], a[:, :1])), 1.0, atol=1e-3)


def test_auxiliary_terms_enter_the_loss_only_when_weighted(model: OursWorldModel) -> None:
    batch = _batch()
    torch.manual_seed(0)
    _, plain, _ = model.loss(*batch)
    weighted = OursWorldModel(
        32, 2, dataclasses.replace(CONFIG, noise_reconstruction_weight=0.5, independence_weight=2.0)
    )
    weighted.load_state_dict(model.state_dict())
    torch.manual_seed(0)
    _, metrics, _ = weighted.loss(*batch)
    assert "noise_only_reconstruction" not in plain and "sz_cross_correlation" not in plain
    expected = plain["model_loss"] + 0.5 * metrics["noise_only_reconstruction"] + 2.0 * metrics["sz_cross_correlation"]
    assert np.isclose(metrics["model_loss"], expected, rtol=1e-5)


def test_adversarial_reward_term_reaches_the_noise_rssm_only() -> None:
    """With ``adversarial_reward_weight`` the noise RSSM has its own optimiser and loss (the model
    loss minus the weighted reward NLL from z); the shared encoder and s never see that term."""
    torch.manual_seed(0)
    weighted = OursWorldModel(32, 2, dataclasses.replace(CONFIG, adversarial_reward_weight=10.0))
    weighted.inner_optimizers = {g.name: torch.optim.Adam(g.parameters, lr=g.lr) for g in weighted.inner_groups()}
    groups = {g.name: g for g in weighted.optimizer_groups()}
    assert set(groups) == {"model", "noise"} and groups["noise"].loss == "noise_loss"
    assert {id(p) for p in groups["noise"].parameters} == {id(p) for p in weighted.parts["noise"].parameters()}
    losses, metrics, _ = weighted.loss(*_batch())
    expected = losses["model_loss"] - 10.0 * metrics["noise_reward_loss"]
    assert torch.allclose(losses["noise_loss"], expected)
    head_grad = torch.autograd.grad(
        losses["noise_loss"] - losses["model_loss"], list(weighted.encoder.parameters()), allow_unused=True,
        retain_graph=True,
    )  # fmt: skip
    # The adversarial term alone does reach the encoder through z ...
    assert any(g is not None and float(g.abs().max()) > 0 for g in head_grad)
    # ... which is why only the noise RSSM's optimiser reads noise_loss.
    assert not {id(p) for p in weighted.encoder.parameters()} & {id(p) for p in groups["noise"].parameters}
    assert OursWorldModel(32, 2, CONFIG).optimizer_groups()[0].name == "model"  # off by default: one optimiser
