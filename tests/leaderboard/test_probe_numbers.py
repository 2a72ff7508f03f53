"""Numbers added to a finished run's probe.json without refitting its probe."""

from __future__ import annotations

from pathlib import Path

import pytest

from leaderboard.harness.protocol import get_protocol
from leaderboard.probe_cli import add_reconstruction_numbers
from leaderboard.rundir import RunDir
from noisy_control.fileio import atomic_write_json

ENV_ID = "NoisyDMC/CheetahRun-diverse-v0"
ENV_KWARGS = {"render_quality": "fast", "procedural_videos": 2, "episode_length": 16}


def _probed_run(root: Path, probe_step: int) -> RunDir:
    """A run directory with a saved debug ``ours`` at step 0 and a probe.json of ``probe_step``
    holding one reconstruction number of its own."""
    import gymnasium as gym

    from agents.zoo import agent_class

    cls = agent_class("ours")
    env = gym.make(ENV_ID, split="test", **ENV_KWARGS)
    run = RunDir(root / "seed_0")
    protocol = get_protocol("smoke", total_steps=16, eval_every=16, eval_episodes=1)
    config = {"env_id": ENV_ID, "agent": "ours", "seed": 0, "protocol": protocol.to_dict(), "env_kwargs": ENV_KWARGS}
    atomic_write_json(run.config_path, config)
    cls.build(env, cls.config_preset("debug")).save(run.checkpoint_dir(0) / "agent")
    run.commit_checkpoint(0, 0, {})
    row = {"env_step": probe_step, "split": "test", "supported": True, "r2_state_from_s": 0.5}
    run.write_probe({**row, "recon_mse_observation": 0.123})  # a number of the first probe
    return run


def test_missing_numbers_are_added_and_the_others_stand(tmp_path: Path) -> None:
    """The added numbers are those a fresh probe of the checkpoint computes (same seeded episodes);
    a number already in probe.json, reconstruction or not, is kept as it was."""
    import gymnasium as gym

    from agents import probe
    from agents.zoo import agent_class

    run = _probed_run(tmp_path, probe_step=0)
    row = add_reconstruction_numbers(run)
    assert run.read_probe() == row
    assert row["r2_state_from_s"] == 0.5 and row["supported"] is True and row["recon_mse_observation"] == 0.123
    env = gym.make(ENV_ID, split="test", **ENV_KWARGS)
    loaded = agent_class("ours").load(run.agent_path(run.read_checkpoint()), env=env)
    fresh = probe.reconstruction_numbers(loaded, env)
    assert {key: row[key] for key in fresh if key != "recon_mse_observation"} == {
        key: value for key, value in fresh.items() if key != "recon_mse_observation"
    }
    assert probe.ADDED_NUMBERS.issubset(row)


def test_a_probe_of_another_step_is_refused(tmp_path: Path) -> None:
    run = _probed_run(tmp_path, probe_step=5000)
    with pytest.raises(ValueError, match="step 5000, the newest checkpoint of 0"):
        add_reconstruction_numbers(run)
    assert "recon_foreground_share" not in run.read_probe()


def test_a_probe_of_a_run_records_what_it_cost(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The probe's wall and CPU seconds land in probe.json (its fits are tested in tests/agents)."""
    from agents import probe
    from leaderboard.probe_cli import probe_run_dir

    def fitted(agent, env, episodes, seed):  # stands for the fits: CPU time that must be counted
        sum(i * i for i in range(2_000_000))
        return {"episodes": float(episodes)}

    monkeypatch.setattr(probe, "probe_agent", fitted)
    monkeypatch.setattr(probe, "reconstruction_numbers", lambda agent, env: {})
    monkeypatch.setattr(probe, "reconstruction_grid", lambda agent, env, out, seed: None)
    run = _probed_run(tmp_path, probe_step=0)
    row = probe_run_dir(run, episodes=8, seed=12345, grid=None)
    assert run.read_probe() == row and row["episodes"] == 8.0
    assert row["probe_cpu_seconds"] > 0.01 and row["probe_cpu_seconds"] <= row["probe_seconds"] * 1.5


@pytest.mark.parametrize("where", ["probe.json", "--grid"])
def test_a_link_where_the_probe_writes_is_refused_before_probing(
    tmp_path: Path, capsys: pytest.CaptureFixture, where: str
) -> None:
    """Refused at once (no agent is loaded: this run has no checkpoint), nothing written through it."""
    from support.rundirs import make_run

    from leaderboard.probe_cli import main

    run = make_run(tmp_path / "runs", ENV_ID, "ours", 0, 1.0)
    outside = tmp_path / "outside.png"
    outside.write_bytes(b"keep")
    link = run.probe_path if where == "probe.json" else tmp_path / "grid.png"
    link.symlink_to(outside)
    argv = [str(run.root), *(["--grid", str(link)] if where == "--grid" else [])]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("noisy-probe: error: ") and err.count("\n") == 1 and f"{link}" in err and "link" in err
    assert outside.read_bytes() == b"keep"
