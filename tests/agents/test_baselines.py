"""What makes DenoisedMDP and TIA themselves, checked on untrained debug models (fast), and the
resume identity of the baselines built on the kit's Gaussian RSSM (DenoisedMDP, TIA, IFactor).

DenoisedMDP: y's prior ignores the action, the policy never reads or imagines y, the reward is
the sum of the part heads, the optional z part. TIA: the mask is a convex combination, its
optimisers each own their parameters, the inner fit lowers the distractor reward head's loss
while the adversarial step makes the distractor stream's reward prediction worse.
"""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import pytest
import torch
from support.resume import assert_resume_is_exact

from agents.denoised_mdp import DenoisedMDPAgent, DenoisedMDPConfig, DenoisedMDPWorldModel
from agents.ifactor import IFactorAgent, IFactorConfig
from agents.kit.imagination import ActorCritic
from agents.kit.losses import scalar_nll
from agents.kit.rssm import RSSM, LatentState
from agents.tia import TIAAgent, TIAConfig, TIAWorldModel

# Unequal part sizes: a part read in place of another fails on shape, not silently.
DENOISED = dataclasses.replace(DenoisedMDPConfig.preset("debug"), y_deterministic_size=24, y_stochastic_size=6)
TIA = dataclasses.replace(TIAConfig.preset("debug"), distractor_deterministic_size=24, distractor_stochastic_size=6)
IFACTOR = dataclasses.replace(IFactorConfig.preset("debug"), mi_warmup_updates=5)  # the MI terms in play by the end


def _batch(steps: int = 5, batch: int = 3, seed: int = 0):
    generator = torch.Generator().manual_seed(seed)
    obs = torch.randint(0, 256, (steps, batch, 32, 32, 3), dtype=torch.uint8, generator=generator)
    actions = torch.rand(steps, batch, 2, generator=generator) * 2 - 1
    rewards = torch.rand(steps, batch, generator=generator)
    is_first = torch.zeros(steps, batch, dtype=torch.bool)
    is_first[0] = True
    return obs, actions, rewards, is_first


def _latents(model, batch: int = 3, seed: int = 1):
    generator = torch.Generator().manual_seed(seed)
    return tuple(
        LatentState(
            torch.randn(batch, p.deterministic_size, generator=generator),
            torch.randn(batch, p.stochastic_size, generator=generator),
        )
        for p in model.parts.values()
    )


@pytest.fixture(scope="module")
def denoised() -> DenoisedMDPWorldModel:
    torch.manual_seed(0)
    return DenoisedMDPWorldModel(32, 2, DENOISED)


def test_y_prior_ignores_the_action_and_x_prior_reads_it(denoised: DenoisedMDPWorldModel) -> None:
    latents = _latents(denoised)
    embedding = torch.randn(3, DENOISED.embedding_size)
    a, b = torch.zeros(3, 2), torch.ones(3, 2)
    _, priors_a, _ = denoised.step(latents, a, embedding, sample=False)
    _, priors_b, _ = denoised.step(latents, b, embedding, sample=False)
    assert torch.equal(priors_a[1].mean, priors_b[1].mean) and torch.equal(priors_a[1].std, priors_b[1].std)
    assert not torch.allclose(priors_a[0].mean, priors_b[0].mean)
    assert denoised.parts["y"].action_size == 0


def test_joint_posterior_reads_both_beliefs(denoised: DenoisedMDPWorldModel) -> None:
    latents = _latents(denoised)
    embedding = torch.randn(3, DENOISED.embedding_size)
    _, _, base = denoised.step(latents, torch.zeros(3, 2), embedding, sample=False)
    moved_y = (latents[0], LatentState(latents[1].belief + 1.0, latents[1].stochastic))
    _, _, after = denoised.step(moved_y, torch.zeros(3, 2), embedding, sample=False)
    # y's belief enters the one posterior network of (x, y): both posteriors move.
    assert not torch.allclose(base[0].mean, after[0].mean) and not torch.allclose(base[1].mean, after[1].mean)


def test_reward_is_the_sum_of_the_part_heads(denoised: DenoisedMDPWorldModel) -> None:
    latents = _latents(denoised)
    x_head, y_head = denoised.reward_head.heads.values()
    expected = x_head(RSSM.features(latents[0])) + y_head(RSSM.features(latents[1]))
    assert torch.allclose(denoised.predict_reward(latents), expected)
    assert torch.allclose(denoised.predict_reward(latents, parts=("x",)), x_head(RSSM.features(latents[0])))
    # Imagination (x only) is rewarded by the x head alone.
    assert torch.allclose(denoised.imagined_reward((latents[0],)), x_head(RSSM.features(latents[0])))


def test_policy_never_reads_or_imagines_y(denoised: DenoisedMDPWorldModel) -> None:
    _, _, start = denoised.loss(*_batch())
    assert len(start) == 1 and start[0].stochastic.shape[-1] == DENOISED.stochastic_size
    actor_critic = ActorCritic(denoised.policy_feature_size, 2, DENOISED)
    assert denoised.policy_feature_size == DENOISED.deterministic_size + DENOISED.stochastic_size
    calls: list[int] = []
    y_modules = [*denoised.parts["y"].modules(), *denoised.reward_head.heads["y"].modules()]
    handles = [m.register_forward_hook(lambda *args: calls.append(1)) for m in y_modules]
    actor_loss, _, _ = actor_critic.losses(denoised, start)
    actor_loss.backward()
    for handle in handles:
        handle.remove()
    assert not calls
    assert all(p.grad is None for p in denoised.parameters())  # the model is frozen for the actor


def test_actor_input_ignores_y() -> None:
    """The actor reads x's features alone (filtering x still reads y's belief: the posterior is
    joint, as in DenoisedMDP)."""
    env = gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=2)
    agent = DenoisedMDPAgent.build(env, DENOISED)
    model = agent.world_model
    latents = _latents(model)
    moved = (latents[0], LatentState(latents[1].belief + 5.0, latents[1].stochastic - 5.0))
    features = model.policy_features(model.select_policy(latents))
    assert torch.equal(features, model.policy_features(model.select_policy(moved)))
    assert torch.equal(features, RSSM.features(latents[0]))


def test_z_part_prior_reads_x_y_and_the_action() -> None:
    torch.manual_seed(0)
    model = DenoisedMDPWorldModel(32, 2, dataclasses.replace(DENOISED, z_part=True))
    assert list(model.parts) == ["x", "y", "z"] and model.probe_parts == {"s": ("x",), "z": ("y", "z")}
    latents = _latents(model)
    embedding = torch.randn(3, DENOISED.embedding_size)
    _, priors_a, _ = model.step(latents, torch.zeros(3, 2), embedding, sample=False)
    _, priors_b, _ = model.step(latents, torch.ones(3, 2), embedding, sample=False)
    assert not torch.allclose(priors_a[2].mean, priors_b[2].mean)  # z is controllable
    assert torch.equal(priors_a[1].mean, priors_b[1].mean)
    losses, metrics, _ = model.loss(*_batch())
    assert {"kl_0", "kl_1", "kl_2"} <= set(metrics) and losses["model_loss"].ndim == 0


@pytest.fixture(scope="module")
def tia() -> TIAWorldModel:
    torch.manual_seed(0)
    return TIAWorldModel(32, 2, TIA)


def test_tia_mask_is_a_convex_combination(tia: TIAWorldModel) -> None:
    images = tia.decode(_latents(tia))
    mask = images["mask"]
    assert mask.shape == (3, 1, 32, 32) and float(mask.min().detach()) >= 0.0 and float(mask.max().detach()) <= 1.0
    expected = mask * images["state"] + (1 - mask) * images["noise"]
    assert torch.allclose(images["observation"], expected)
    low = torch.minimum(images["state"], images["noise"]) - 1e-6
    high = torch.maximum(images["state"], images["noise"]) + 1e-6
    assert bool(((images["observation"] >= low) & (images["observation"] <= high)).all())


def test_tia_streams_have_their_own_encoders_and_action_priors(tia: TIAWorldModel) -> None:
    assert tia.parts["task"].action_size == tia.parts["distractor"].action_size == 2
    latents = _latents(tia)
    embedding = torch.randn(3, 2 * TIA.embedding_size)
    moved = embedding.clone()
    moved[:, TIA.embedding_size :] += 1.0  # only the distractor encoder's half
    _, _, base = tia.step(latents, torch.zeros(3, 2), embedding, sample=False)
    _, _, after = tia.step(latents, torch.zeros(3, 2), moved, sample=False)
    assert torch.equal(base[0].mean, after[0].mean) and not torch.allclose(base[1].mean, after[1].mean)


def test_tia_optimisers_partition_the_parameters() -> None:
    agent = TIAAgent.build(gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=2), TIA)
    assert set(agent.model_optimizers) == {"model", "distractor", "decoder"}
    assert set(agent.world_model.inner_optimizers) == {"distractor_reward"}
    model = agent.world_model
    groups = {g.name: {id(p) for p in g.parameters} for g in model.optimizer_groups()}
    assert {id(p) for p in model.encoder.distractor.parameters()} <= groups["distractor"]
    assert {id(p) for p in model.reward_head.parameters()} <= groups["model"]
    assert {id(p) for p in model.mask_conv.parameters()} <= groups["decoder"]
    assert not {id(p) for p in model.distractor_reward_head.parameters()} & set().union(*groups.values())


def _adversarial_ratio(scale: float) -> tuple[list[float], float]:
    """(the head's NLL before and after the inner fit, NLL after / before one optimiser step) of the fitted distractor
    reward head, the head held fixed across the step; rewards the distractor stream can predict
    (the standardised brightness of each frame)."""
    torch.manual_seed(0)
    cfg = dataclasses.replace(
        TIA, adversarial_reward_scale=scale, distractor_reward_iterations=50, model_lr=1e-3, distractor_reward_lr=3e-3
    )
    agent = TIAAgent.build(gym.make("NoisySynthetic/Dot-diverse-v0", num_distractors=2), cfg)
    model = agent.world_model
    obs, actions, _, is_first = _batch(steps=6, batch=4, seed=3)
    brightness = obs.float().mean((-1, -2, -3))
    rewards = (brightness - brightness.mean()) / brightness.std()

    def distractor_features() -> torch.Tensor:
        torch.manual_seed(5)  # the posterior samples model.loss draws below
        with torch.no_grad():
            latents, _, _ = model.observe(obs, actions, is_first)
        return RSSM.features(model.stack(latents)[1])

    features = distractor_features()

    def head_loss() -> torch.Tensor:
        return scalar_nll(model.distractor_reward_head(features), rewards)

    with torch.no_grad():
        unfitted = float(head_loss())
    torch.manual_seed(5)
    losses, _, _ = model.loss(obs, actions, rewards, is_first)  # fits the head, then the adversarial term
    with torch.no_grad():
        before = float(head_loss())
    agent._step_model(losses)  # the head is in no main optimiser: it stays as fitted
    with torch.no_grad():
        after = float(scalar_nll(model.distractor_reward_head(distractor_features()), rewards))
    return [unfitted, before], after / before


def test_tia_adversarial_step_hides_the_reward_from_the_distractor_stream() -> None:
    """The inner fit lowers the distractor reward head's loss; the distractor optimiser's step
    then makes the reward less predictable from the distractor stream. Measured: the fit takes
    the head's NLL from 0.49 to 0.034; one step multiplies it by 1.33 with TIA's weight 2e4, by
    1.015 without the term."""
    fit, adversarial = _adversarial_ratio(20000.0)
    assert fit[-1] < 0.5 * fit[0]  # the fitted head's loss goes down
    _, control = _adversarial_ratio(0.0)
    assert adversarial > 1.1 and adversarial > control + 0.1


@pytest.mark.parametrize(
    "agent_class", [DenoisedMDPAgent, TIAAgent, IFactorAgent], ids=["denoised-mdp", "tia", "ifactor"]
)
def test_resume_is_identical_to_an_uninterrupted_run(agent_class, tmp_path) -> None:
    """Killed at an evaluation point and resumed from its checkpoint, a run ends with the same
    weights as one that never stopped (every optimiser's state, TIA's and IFactor's inner ones
    included, and IFactor's count of updates that starts its MI terms)."""
    base = {DenoisedMDPAgent: DENOISED, TIAAgent: TIA, IFactorAgent: IFACTOR}[agent_class]
    assert_resume_is_exact(agent_class, base, tmp_path)
