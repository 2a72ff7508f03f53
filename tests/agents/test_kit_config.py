"""The config layers: each agent's config holds only the fields it reads, presets are one
mechanism, ``--set`` refuses a field the agent does not have, and old saved configs still load."""

from __future__ import annotations

import dataclasses

import pytest

from agents.dreamerv3.config import DreamerV3Config
from agents.ifactor import IFactorConfig
from agents.kit.config import TrainingConfig, WorldModelConfig
from agents.kit.fields import parse_override
from agents.zoo import AGENTS, agent_class, world_model_agents


def _fields(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


@pytest.mark.parametrize("name", list(AGENTS))
def test_every_agent_has_the_paper_and_debug_presets_as_config_data(name: str) -> None:
    cls = agent_class(name)
    for preset in ("paper", "debug"):
        config = cls.config_preset(preset)
        assert config == type(config).preset(preset)  # one mechanism: the config class's PRESETS
    with pytest.raises(ValueError, match=r"unknown preset 'nope' .* choose from paper, debug"):
        cls.config_preset("nope")


def test_dreamerv3_carries_the_loop_fields_and_its_own_not_the_kits_gaussian_model() -> None:
    assert _fields(TrainingConfig) <= _fields(DreamerV3Config)
    kit_model_only = _fields(WorldModelConfig) - _fields(TrainingConfig) - {"deterministic_size", "free_nats"}
    assert kit_model_only.isdisjoint(_fields(DreamerV3Config)), kit_model_only & _fields(DreamerV3Config)
    assert "kl_scale" not in _fields(IFactorConfig)  # its KL weights are per block
    assert "hidden_size" not in _fields(agent_class("denoised-mdp").config_class)  # widths follow beliefs


@pytest.mark.parametrize(("name", "field"), [("dreamerv3", "encoder_channels"), ("ifactor", "kl_scale")])
def test_set_refuses_a_field_the_agent_does_not_have_by_name(name: str, field: str) -> None:
    config_class = agent_class(name).config_class
    with pytest.raises(ValueError, match=rf"{config_class.__name__} has no field '{field}'"):
        parse_override(config_class, field, "1")


def test_a_saved_config_with_retired_fields_still_loads_and_unknown_ones_do_not() -> None:
    saved = DreamerV3Config.preset("debug").to_dict()
    old = {**saved, "encoder_channels": [32, 64, 128, 256], "kl_scale": None, "min_std": 0.1}
    assert DreamerV3Config.from_dict(old) == DreamerV3Config.preset("debug")
    with pytest.raises(ValueError, match="unknown config fields"):
        DreamerV3Config.from_dict({**saved, "encoder_chanels": [1]})


def test_presets_merge_from_the_base_class_up() -> None:
    debug = agent_class("ours").config_preset("debug")
    assert debug.batch_size == 16  # TrainingConfig's debug
    assert debug.encoder_channels == (8, 16, 32, 32)  # WorldModelConfig's debug
    assert debug.free_nats == 0.0  # OursConfig's debug, over WorldModelConfig's 1.0
    assert agent_class("ours-separated").config_preset("debug").free_nats == 1.0
    assert set(world_model_agents()) <= set(AGENTS)


@pytest.mark.parametrize("name", world_model_agents())
def test_the_cpu_preset_is_debug_with_the_papers_dmc_learning_settings_15_updates_and_a_larger_state(
    name: str,
) -> None:
    cls = agent_class(name)
    cpu, debug = cls.config_preset("cpu"), cls.config_preset("debug")
    changed = {f.name for f in dataclasses.fields(cpu) if getattr(cpu, f.name) != getattr(debug, f.name)}
    sizes = {"deterministic_size", "hidden_size"}  # the state part only: noise parts keep debug's
    assert changed <= {"discount", "imagination_horizon", "return_lambda", "train_steps", *sizes}, changed
    assert cpu.deterministic_size == 128 and getattr(cpu, "hidden_size", 128) == 128
    assert (cpu.imagination_horizon, cpu.return_lambda, cpu.prefill) == (15, 0.95, debug.prefill)
    assert cpu.discount == (0.997 if name == "dreamerv3" else 0.99)  # DreamerV3's own gamma
    assert (cpu.train_steps, cpu.train_every) == (15, 100)


def _numeric(hint) -> bool:
    import typing

    args = set(typing.get_args(hint)) - {type(None), Ellipsis}
    return hint in (int, float) or (bool(args) and args <= {int, float})


@pytest.mark.parametrize("name", list(AGENTS))
def test_every_numeric_field_has_a_range_from_its_name(name: str) -> None:
    from agents.kit.bounds import bounds
    from agents.kit.fields import field_types

    config = agent_class(name).config_preset("debug")
    fields = field_types(type(config))
    unbounded = [key for key, hint in fields.items() if _numeric(hint) and bounds(key) is None]
    assert unbounded == [], f"{name}: no range for {unbounded} (add one to agents/kit/bounds.py)"


@pytest.mark.parametrize(
    ("name", "override", "message"),
    [
        ("ours", "batch_size=0", r"batch_size must be in \[1, 4096\], got 0"),
        ("ours", "deterministic_size=-4", "deterministic_size must be in"),
        ("ours", "discount=1.5", r"discount must be in \(0, 1\], got 1.5"),
        ("ours", "free_nats=-1", "free_nats must be in"),
        ("ours", "train_steps=-1", "train_steps must be in"),
        ("ours", "train_every=0", "train_every must be in"),
        ("tia", "model_lr=0", r"model_lr must be in \(0, 1\]"),
        ("ifactor", "block_kl_weights=[1,-1,1,1]", "block_kl_weights must be in"),
        ("sb3-ppo", "n_steps=0", "n_steps must be in"),
        ("ours", "hidden_size=100000", r"in \[1, 16384\], got 100000 \(one layer .* 1 GiB"),
    ],
)
def test_values_outside_their_meaning_are_refused_by_name(name: str, override: str, message: str) -> None:
    cls = agent_class(name)
    key, text = override.split("=", 1)
    config = cls.config_preset("debug")
    with pytest.raises(ValueError, match=message):
        dataclasses.replace(config, **{key: parse_override(type(config), key, text)})


def test_every_upper_bound_beyond_a_fraction_says_what_it_would_cost() -> None:
    import math

    from agents.kit.bounds import EXACT, SUFFIXES, WHY_HIGH

    for name, (_, high, _) in [*EXACT.items(), *SUFFIXES]:
        assert math.isfinite(high), name
        assert high <= 1 or high in WHY_HIGH, f"{name}'s bound {high:g} names no cost"


def test_the_random_policy_has_every_preset_of_the_world_model_agents() -> None:
    """A set of --preset cpu schedules the random floor with it: it failed after its folder was made."""
    from agents.adapters.random_agent import RandomConfig
    from agents.zoo import agent_class, world_model_agents

    presets = {name for agent in world_model_agents() for name in agent_class(agent).config_class.preset_names()}
    assert presets <= set(RandomConfig.preset_names())
