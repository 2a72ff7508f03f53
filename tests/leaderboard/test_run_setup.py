"""``leaderboard.run_setup``: what a run's config says about its env, read without Gymnasium."""

from __future__ import annotations

import dataclasses

import pytest

from leaderboard.harness.protocol import get_protocol
from leaderboard.run_setup import ENV_ID_RE, recorded_action_repeat, recorded_episode_length
from noisy_control.registry import list_ids

ODD_IDS = ["a", "ns/name-v0", "ns/name", "name-v12", "ns:x/n.a.m-e-v3", "two/slash/es-v0", "sp ace-v0", "new\nline",
           "ns/", "/name", "name-v", "-v0", "x<b>-v0", "ns/ná-v0", ""]  # fmt: skip


@pytest.mark.parametrize("env_id", [*list_ids()[::10], *ODD_IDS])
def test_the_env_id_grammar_is_gymnasiums(env_id: str) -> None:
    from gymnasium.envs.registration import ENV_ID_RE as GYMNASIUM_ENV_ID_RE

    assert bool(ENV_ID_RE.fullmatch(env_id)) == bool(GYMNASIUM_ENV_ID_RE.fullmatch(env_id))


def test_the_action_repeat_is_the_test_envs_then_the_keywords_then_the_ids() -> None:
    dot = "NoisySynthetic/Dot-diverse-v0"  # registers action_repeat 2
    assert recorded_action_repeat({"env_id": dot}) == 2
    assert recorded_action_repeat({"env_id": dot, "env_kwargs": {"action_repeat": 4}}) == 4
    assert recorded_action_repeat({"env_id": dot, "test_env_spec": {"kwargs": {"action_repeat": 3}}}) == 3
    assert recorded_action_repeat({"env_id": "Someone/Else-v0"}) == 1
    with pytest.raises(ValueError, match="records action_repeat 3, but the run's env keywords give 4"):
        recorded_action_repeat({"env_id": dot, "test_env_spec": {"kwargs": {"action_repeat": 3}},
                                "env_kwargs": {"action_repeat": 4}})  # fmt: skip
    with pytest.raises(ValueError, match="action_repeat '2' is not a whole number"):
        recorded_action_repeat({"env_id": dot, "env_kwargs": {"action_repeat": "2"}})


def test_the_episode_length_is_the_keywords_then_the_protocols_then_the_ids() -> None:
    dot, smoke = "NoisySynthetic/Dot-diverse-v0", get_protocol("smoke")  # 200 registered, 100 in smoke
    unbounded = dataclasses.replace(smoke, episode_steps=None)
    assert recorded_episode_length({"env_id": dot}, unbounded) == 200
    assert recorded_episode_length({"env_id": dot}, smoke) == smoke.episode_steps == 100
    assert recorded_episode_length({"env_id": dot, "env_kwargs": {"episode_length": 40}}, smoke) == 40
    assert recorded_episode_length({"env_id": "Someone/Else-v0"}, unbounded) is None
    spec = {"test_env_spec": {"kwargs": {"episode_length": 40}}}
    assert recorded_episode_length({"env_id": "Someone/Else-v0", **spec}, unbounded) == 40
    with pytest.raises(ValueError, match="records episode_length 40, but the run's env keywords and protocol give 100"):
        recorded_episode_length({"env_id": dot, **spec}, smoke)
