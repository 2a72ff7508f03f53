"""Brief trainings on the synthetic env: the world model's loss falls; save, load, probe and
resume work on a trained agent.

One ``ours`` agent is trained briefly (BRIEF_ENV_STEPS) once per module and shared by the tests.
What a longer training learns (the state in s, the reward, the actor) is checked in
tests/agents/test_agents_learning.py, out of the default run.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch
from support.dot_training import ENV_ID, make_env, one_thread, train_ours

from agents.dreamer import DreamerAgent
from agents.ours import OursAgent
from agents.probe import load_saved_agent, probe_agent, reconstruction_grid
from leaderboard.probe_cli import main

# 120 updates of the debug preset: the loss check measured 0.17 of the untrained model's loss
# (model and reconstruction, seed 0) against its bound of 0.6.
BRIEF_ENV_STEPS = 1000


@pytest.fixture(scope="module")
def single_thread():
    with one_thread():
        yield


@pytest.fixture(scope="module")
def trained():
    return train_ours(BRIEF_ENV_STEPS)


def test_world_model_loss_falls(trained) -> None:
    agent, untrained = trained
    batch = agent.sample_batch()
    args = (batch["obs"], batch["action"], batch["reward"], batch["is_first"])
    with torch.no_grad():
        torch.manual_seed(0)
        before = untrained.loss(*args)[1]
        torch.manual_seed(0)
        after = agent.world_model.loss(*args)[1]
    assert after["model_loss"] < 0.6 * before["model_loss"]
    assert after["reconstruction"] < 0.6 * before["reconstruction"]


@pytest.mark.parametrize(
    ("file", "damage", "words"),
    [
        ("agent_config.json", lambda meta: meta.pop("config"), "no 'config' object"),
        ("agent_config.json", lambda meta: meta.update(env_kwargs=[1]), "env_kwargs is not an object"),
        ("state.json", lambda state: state.pop("updates"), "whole numbers env_steps, updates"),
        ("state.json", lambda state: state.update(env_steps="5"), "whole numbers env_steps, updates"),
    ],
)
def test_a_saved_agent_with_damaged_files_is_refused_naming_the_file(trained, tmp_path, file, damage, words) -> None:
    agent, _ = trained
    agent.save(tmp_path / "run")
    meta = json.loads((tmp_path / "run" / file).read_text())
    damage(meta)
    (tmp_path / "run" / file).write_text(json.dumps(meta))
    with pytest.raises(ValueError, match=words) as error:
        OursAgent.load(tmp_path / "run")
    assert str(tmp_path / "run" / file) in str(error.value)


def test_save_load_identical_actions(trained, tmp_path) -> None:
    agent, _ = trained
    agent.save(tmp_path / "run")
    assert not (tmp_path / "run" / "config.json").exists()  # never confused with a run's config
    meta = json.loads((tmp_path / "run" / "agent_config.json").read_text())
    assert meta["agent_name"] == "ours" and "agent" not in meta  # a zoo name, never a module path
    assert meta["env_id"] == ENV_ID and meta["env_kwargs"]["num_distractors"] == 2
    assert meta["config"]["decoder_depth"] == 8
    loaded = OursAgent.load(tmp_path / "run")  # env rebuilt from the saved ID and kwargs
    assert loaded.env_steps == agent.env_steps == BRIEF_ENV_STEPS
    obs, _ = make_env(split="test").reset(seed=3)
    for deterministic in (True, False):
        state_a = state_b = None
        for _ in range(5):
            torch.manual_seed(1)
            a, state_a = agent.predict(obs, state_a, deterministic=deterministic)
            torch.manual_seed(1)
            b, state_b = loaded.predict(obs, state_b, deterministic=deterministic)
            assert np.array_equal(a, b)
    batch_actions, _ = loaded.predict(np.stack([obs, obs]), None, np.array([True, True]), deterministic=True)
    assert batch_actions.shape == (2, 2)


def test_probe_saved_agent_grid_and_cli(trained, tmp_path, capsys) -> None:
    agent, _ = trained
    agent.save(tmp_path / "run")
    loaded = load_saved_agent(tmp_path / "run")
    result = probe_agent(loaded, loaded.env, episodes=4)
    assert {"r2_state_from_s", "r2_noise_from_z"} <= set(result)
    png = reconstruction_grid(loaded, loaded.env, tmp_path / "grid.png")
    import cv2

    image = cv2.imread(str(png))
    assert image is not None and image.shape[0] == 5 * 3 * 34  # five rows: obs, recon, state, noise, mask
    assert main([str(tmp_path / "run"), "--json", "--episodes", "3"]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert {"r2_state_from_s", "r2_state_from_z", "r2_noise_from_s", "r2_noise_from_z"} <= set(printed)


def _dreamer_config():
    cfg = DreamerAgent.config_preset("debug")
    return dataclasses.replace(cfg, prefill=400, train_steps=3, train_every=100)


def test_dreamer_loss_falls_and_resume_is_exact(single_thread, tmp_path) -> None:
    """An uninterrupted run and a run killed at an evaluation point and resumed end identical."""
    calls_a: list[int] = []
    agent_a = DreamerAgent.build(make_env(), _dreamer_config())
    agent_a.learn(1200, callback=lambda steps, _: calls_a.append(steps), eval_every=400)
    assert calls_a == [400, 800, 1200]

    calls_b: list[int] = []

    def stop_at_800(steps: int, agent) -> bool:
        calls_b.append(steps)
        if steps == 800:
            agent.save(tmp_path / "ckpt")
            return False
        return True

    agent_b = DreamerAgent.build(make_env(), _dreamer_config())
    agent_b.learn(1200, callback=stop_at_800, eval_every=400)
    resumed = DreamerAgent.load(tmp_path / "ckpt", make_env())
    assert resumed.env_steps == 800
    resumed.learn(1200, callback=lambda steps, _: calls_b.append(steps), eval_every=400)
    assert calls_b == [400, 800, 1200]
    assert resumed.updates == agent_a.updates
    for p, q in zip(agent_a.world_model.parameters(), resumed.world_model.parameters(), strict=True):
        assert torch.allclose(p, q, atol=1e-6)
    for p, q in zip(agent_a.actor_critic.parameters(), resumed.actor_critic.parameters(), strict=True):
        assert torch.allclose(p, q, atol=1e-6)
    # And the model learned something in those few updates.
    batch = agent_a.sample_batch()
    fresh = DreamerAgent.build(make_env(), _dreamer_config())
    args = (batch["obs"], batch["action"], batch["reward"], batch["is_first"])
    with torch.no_grad():
        trained_loss = agent_a.world_model.loss(*args)[0]["model_loss"]
        assert trained_loss < 0.8 * fresh.world_model.loss(*args)[0]["model_loss"]
