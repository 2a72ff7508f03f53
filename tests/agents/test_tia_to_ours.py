"""The chain from TIA to ``ours`` (agents.tia_to_ours): one TIA feature off per link, ending at
``ours`` exactly, every link a config the harness can rebuild from its ``--set`` strings."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from agents.ours import OursConfig, OursWorldModel
from agents.tia import TIAConfig
from agents.tia_to_ours import ORDER, chain, tia_features
from leaderboard.harness.factory import apply_overrides


def _differing(a: OursConfig, b: OursConfig) -> set[str]:
    return {f.name for f in dataclasses.fields(a) if getattr(a, f.name) != getattr(b, f.name)}


@pytest.mark.parametrize("preset", ["debug", "cpu", "paper"])
def test_each_link_takes_off_one_feature_and_the_last_is_ours(preset: str) -> None:
    links = chain(preset)
    features = tia_features(preset)
    assert len(links) == len(ORDER) + 1 and len({link.name for link in links}) == len(links)
    assert links[-1].config(preset) == OursConfig.preset(preset)
    for before, after, feature in zip(links[:-1], links[1:], ORDER, strict=True):
        changed = _differing(before.config(preset), after.config(preset))
        assert changed and changed <= set(features[feature]), (after.name, changed)


def test_the_first_link_has_tias_numbers_and_structure() -> None:
    tia = TIAConfig.preset("cpu")
    first = chain("cpu")[0].config("cpu")
    assert (first.encoder_per_part, first.noise_prior_action, first.posterior) == (True, True, "independent")
    assert first.symmetric_decoders and first.noise_decoder_width == 1.0
    assert first.adversarial_reward_weight == tia.adversarial_reward_scale
    assert first.adversarial_reward_iterations == tia.distractor_reward_iterations
    assert first.noise_reconstruction_weight == tia.distractor_reconstruction_scale
    assert (first.kl_scale, first.kl_noise_weight) == (tia.kl_scale, tia.distractor_kl_scale)
    assert first.free_nats == first.free_nats_noise == tia.free_nats


@pytest.mark.parametrize("index", range(len(ORDER) + 1))
def test_every_link_is_rebuilt_from_its_set_strings_and_computes_a_loss(index: int) -> None:
    link = chain("debug")[index]
    config = dataclasses.replace(link.config("debug"), device="cpu")
    assert apply_overrides(dataclasses.replace(OursConfig.preset("debug"), device="cpu"), link.set_strings()) == config
    torch.manual_seed(0)
    model = OursWorldModel(32, 2, config)
    model.inner_optimizers = {g.name: torch.optim.Adam(g.parameters, lr=g.lr) for g in model.inner_groups()}
    obs = torch.randint(0, 256, (4, 2, 32, 32, 3), dtype=torch.uint8)
    actions, rewards = torch.rand(4, 2, 2) * 2 - 1, torch.rand(4, 2)
    is_first = torch.zeros(4, 2, dtype=torch.bool)
    is_first[0] = True
    losses, _, _ = model.loss(obs, actions, rewards, is_first)
    assert all(torch.isfinite(loss) for loss in losses.values())
    groups = model.optimizer_groups()  # every parameter in exactly one group
    owned = [id(p) for group in groups for p in group.parameters]
    inner = {id(p) for group in model.inner_groups() for p in group.parameters}
    assert len(owned) == len(set(owned)) and set(owned) | inner == {id(p) for p in model.parameters()}
    if config.encoder_per_part and config.adversarial_reward_weight > 0:  # TIA's distractor group
        noise = next(group for group in groups if group.name == "noise")
        assert {id(p) for p in model.encoder.noise.parameters()} <= {id(p) for p in noise.parameters}
