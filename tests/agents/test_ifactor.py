"""What makes IFactor itself: the blocks' dependencies, reward and policy on the reward-relevant
blocks only, the MINE estimator, and the MI terms joining after their warm-up."""

from __future__ import annotations

import dataclasses

import pytest
import torch
from torch import nn

from agents.ifactor import MI_TERMS, IFactorConfig, IFactorWorldModel, mine_lower_bound
from agents.kit.imagination import ActorCritic
from agents.kit.rssm import LatentState

# Blocks of unequal sizes: a block read in place of another fails on shape.
CONFIG = dataclasses.replace(IFactorConfig.preset("debug"), other_deterministic_size=12, other_stochastic_size=3)


@pytest.fixture(scope="module")
def model() -> IFactorWorldModel:
    torch.manual_seed(0)
    return IFactorWorldModel(32, 2, CONFIG)


def _latents(model: IFactorWorldModel, seed: int = 1):
    generator = torch.Generator().manual_seed(seed)
    return tuple(
        LatentState(
            torch.randn(3, p.deterministic_size, generator=generator),
            torch.randn(3, p.stochastic_size, generator=generator),
        )
        for p in model.parts.values()
    )


def _priors(model: IFactorWorldModel, latents, action):
    embedding = torch.zeros(3, CONFIG.embedding_size)
    return model.step(latents, action, embedding, sample=False)[1]


def _moved(latents, block: int):
    out = list(latents)
    out[block] = LatentState(latents[block].belief, latents[block].stochastic + 1.0)
    return tuple(out)


def test_action_enters_the_controllable_blocks_only(model: IFactorWorldModel) -> None:
    latents = _latents(model)
    a, b = _priors(model, latents, torch.zeros(3, 2)), _priors(model, latents, torch.ones(3, 2))
    changed = [not torch.allclose(p.mean, q.mean) for p, q in zip(a, b, strict=True)]
    assert changed == [True, False, True, False]


@pytest.mark.parametrize(
    ("block", "expected"),
    [(0, [True, True, False, False]), (1, [True, True, False, False]), (2, [False, False, True, False]),
     (3, [False, False, False, True])],
)  # fmt: skip
def test_block_priors_read_the_blocks_the_paper_names(model: IFactorWorldModel, block: int, expected) -> None:
    """h1 from [s1, s2, a], h2 from [s1, s2], h3 from [s3, a], h4 from [s4] (all at t-1)."""
    latents = _latents(model)
    base = _priors(model, latents, torch.zeros(3, 2))
    moved = _priors(model, _moved(latents, block), torch.zeros(3, 2))
    assert [not torch.allclose(p.mean, q.mean) for p, q in zip(base, moved, strict=True)] == expected


def test_reward_reads_the_reward_relevant_blocks_only(model: IFactorWorldModel) -> None:
    latents = tuple(
        LatentState(lat.belief.requires_grad_(), lat.stochastic.requires_grad_()) for lat in _latents(model)
    )
    tensors = [t for lat in latents for t in lat]
    grads = torch.autograd.grad(model.predict_reward(latents).sum(), tensors, allow_unused=True)
    assert [g is not None for g in grads] == [True, True, True, True, False, False, False, False]


def test_policy_imagines_s1_and_s2_together_and_never_s3_s4(model: IFactorWorldModel) -> None:
    obs = torch.randint(0, 256, (5, 3, 32, 32, 3), dtype=torch.uint8)
    is_first = torch.zeros(5, 3, dtype=torch.bool)
    is_first[0] = True
    with torch.no_grad():  # no agent here: no critic optimiser to fit with
        _, _, start = model.loss(obs, torch.zeros(5, 3, 2), torch.rand(5, 3), is_first)
    assert len(start) == 2
    assert model.policy_feature_size == model.parts["s1"].feature_size + model.parts["s2"].feature_size
    calls: list[int] = []
    handles = [
        m.register_forward_hook(lambda *a: calls.append(1)) for b in ("s3", "s4") for m in model.parts[b].modules()
    ]
    actor_critic = ActorCritic(model.policy_feature_size, 2, CONFIG)
    actor_critic.losses(model, start)
    for handle in handles:
        handle.remove()
    assert not calls


def test_mine_bound_separates_dependent_from_independent_samples() -> None:
    torch.manual_seed(0)
    x = torch.randn(512, 2)
    cases = {"dependent": x[:, :1] + 0.1 * torch.randn(512, 1), "independent": torch.randn(512, 1)}
    bounds = {}
    for name, y in cases.items():
        critic = nn.Sequential(nn.Linear(3, 32), nn.ELU(), nn.Linear(32, 1))
        optimizer = torch.optim.Adam(critic.parameters(), lr=3e-3)
        for _ in range(300):
            loss = -mine_lower_bound(critic, x, y)
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
        bounds[name] = float(mine_lower_bound(critic, x, y).detach())
    # I(x0; x0 + 0.1 noise) is about 2.3 nats; independent samples have 0.
    assert bounds["dependent"] > 1.0 and bounds["independent"] < 0.2


def test_mi_terms_join_after_the_warmup_and_critics_train_apart() -> None:
    torch.manual_seed(0)
    cfg = dataclasses.replace(CONFIG, mi_warmup_updates=1)
    model = IFactorWorldModel(32, 2, cfg)
    model.inner_optimizers = {
        g.name: torch.optim.Adam(g.parameters, lr=g.lr) for g in model.inner_groups()
    }  # as the agent sets them
    critics = {id(p) for p in model.mi_critics.parameters()}
    assert not critics & {id(p) for g in model.optimizer_groups() for p in g.parameters}
    obs = torch.randint(0, 256, (5, 3, 32, 32, 3), dtype=torch.uint8)
    is_first = torch.zeros(5, 3, dtype=torch.bool)
    is_first[0] = True
    batch = (obs, torch.rand(5, 3, 2), torch.rand(5, 3), is_first)
    before = [p.clone() for p in model.mi_critics.parameters()]
    _, first, _ = model.loss(*batch)
    assert not any(key.startswith("mi_") for key in first)  # update 1: still warming up
    assert any(not torch.equal(p, q) for p, q in zip(before, model.mi_critics.parameters(), strict=True))
    _, second, _ = model.loss(*batch)
    assert {f"mi_{name}" for name, *_ in MI_TERMS} <= set(second)
