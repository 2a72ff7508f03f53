"""End to end through the console scripts: noisy-eval (smoke protocol) then noisy-leaderboard."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from support.commands import leaderboard, noisy_eval

# Smoke protocol, cut further so that the test costs ~30 s: a few world-model updates only.
SMALL = (
    "--protocol",
    "smoke",
    "--env",
    "NoisySynthetic/Dot-diverse-v0",
    "--total-steps",
    "600",
    "--eval-every",
    "300",
    "--eval-episodes",
    "1",
    "--episode-steps",
    "50",
    "--no-progress",
)


def test_smoke_run_then_leaderboard(tmp_path: Path) -> None:
    out = tmp_path / "runs"
    ours = noisy_eval(*SMALL, "--agent", "ours", "--set", "train_steps=1", "--out", str(out))
    assert ours.returncode == 0, ours.stderr[-3000:]
    assert "NoisySynthetic/Dot-diverse-v0  ours" in ours.stdout and "done" in ours.stdout
    # Two more runs in parallel worker processes; a third that fails must not stop them.
    rand = noisy_eval(*SMALL, "--agent", "random", "--seeds", "2", "--workers", "2", "--out", str(out))
    assert rand.returncode == 0, rand.stderr[-3000:]

    run = out / "NoisySynthetic__Dot-diverse-v0" / "ours" / "seed_0"
    config = json.loads((run / "config.json").read_text())
    assert config["protocol"]["total_steps"] == 600 and config["agent_preset"] == "debug"
    assert config["agent_config"]["train_steps"] == 1 and config["test_env_spec"]["kwargs"]["split"] == "test"
    assert config["test_noise_setup"]["num_distractors"] == 4 and config["test_noise_setup"]["split"] == "test"
    rows = [json.loads(line) for line in (run / "evals.jsonl").read_text().splitlines()]
    assert [r["env_step"] for r in rows] == [300, 600] and all(len(r["returns"]) == 1 for r in rows)
    probe = json.loads((run / "probe.json").read_text())  # the harness probes the final agent
    assert probe["env_step"] == 600 and probe["supported"] and "r2_state_from_s" in probe
    assert (run / "reconstruction.png").exists()
    assert not json.loads((out / "NoisySynthetic__Dot-diverse-v0" / "random" / "seed_0" / "probe.json").read_text())[
        "supported"
    ]

    again = noisy_eval(*SMALL, "--agent", "ours", "--out", str(out))  # other config, same dir
    assert again.returncode == 1 and "another config" in again.stderr and "log:" in again.stderr

    plots = tmp_path / "plots"
    board = leaderboard(str(out), "--plots", str(plots), "--bootstrap-reps", "200")
    assert board.returncode == 0, board.stderr[-3000:]
    print(board.stdout)
    assert "| Task | ours | random |" in board.stdout
    assert "| Dot |" in board.stdout and "**" in board.stdout  # the best cell of the row is bold
    assert "budget: 600 steps, eval 1x50 every 300" in board.stdout
    assert "| P(ours > X) | value | 95 % CI |" in board.stdout
    assert (
        "probe NoisySynthetic/Dot-diverse-v0 ours seed 0, budget 600 steps, eval 1x50 every 300: r2_state_from_s="
        in board.stdout
    )
    assert "probes not available for agent random" in board.stdout
    assert list(plots.glob("curves_*.png")) and list(plots.glob("reconstruction_*ours_s0_*.png"))
    for fmt, marker in (("latex", r"\begin{tabular}"), ("csv", "table,task,column,source")):
        other = leaderboard(str(out), "--format", fmt, "--no-probes", "--bootstrap-reps", "100")
        assert other.returncode == 0 and marker in other.stdout
    site = tmp_path / "site"
    page = leaderboard(str(out), "--format", "html", "--out", str(site), "--bootstrap-reps", "100")
    assert page.returncode == 0, page.stderr[-3000:]
    html = (site / "index.html").read_text(encoding="utf-8")
    for section in ("budget: 600 steps", "learning curves", "IQM", "optimality gap", "P(ours &gt; X)",
                    "r2_state_from_s", "reconstruction grid of", "config and noise setup"):  # fmt: skip
        assert section in html, section
    assert sorted(p.suffix for p in (site / "assets").iterdir()) == [".png", ".svg", ".svg"]


def test_empty_runs_folder_says_so(tmp_path: Path) -> None:
    result = leaderboard(str(tmp_path))
    assert result.returncode == 1 and "no runs found under" in result.stderr


@pytest.mark.slow
def test_default_smoke_protocol_quick_start(tmp_path: Path) -> None:
    """The README quick start exactly as written (a few minutes on 2 cores)."""
    result = noisy_eval("--protocol", "smoke", "--out", str(tmp_path / "runs"), timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    assert leaderboard(str(tmp_path / "runs")).returncode == 0
