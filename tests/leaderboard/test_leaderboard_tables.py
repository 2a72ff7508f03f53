"""The leaderboard on hand-made run directories whose answer is known."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from support.rundirs import make_run

from leaderboard import cli
from leaderboard.records import load_runs
from leaderboard.rundir import RunDir
from leaderboard.tables import build_table, render_csv, render_latex, render_markdown
from noisy_control.fileio import atomic_write_json

FINALS = {  # (env, agent) -> final mean return of seeds 0, 1, 2
    ("NoisyDMC/CheetahRun-diverse-v0", "ours"): [500.0, 520.0, 540.0],
    ("NoisyDMC/CheetahRun-diverse-v0", "dreamer"): [100.0, 150.0, 200.0],
    ("NoisyDMC/WalkerRun-diverse-v0", "ours"): [400.0, 440.0, 480.0],
    ("NoisyDMC/WalkerRun-diverse-v0", "dreamer"): [500.0, 500.0, 500.0],
}


@pytest.fixture
def runs_dir(tmp_path: Path) -> Path:
    for (env_id, agent), finals in FINALS.items():
        for seed, final in enumerate(finals):
            make_run(tmp_path, env_id, agent, seed, final)
    return tmp_path


def test_paper_layout_with_reported_columns(runs_dir: Path) -> None:
    runs, problems = load_runs(runs_dir)
    assert len(runs) == 12 and not problems
    from leaderboard.reported import load_reported

    table = build_table("diverse", runs, load_reported("table1"))
    text = render_markdown(table)
    # Each measured agent beside the paper's column of the same method, the paper's others after.
    # (`dreamer`, the Dreamer v1-style agent, has no paper column: the paper's Dreamer is DreamerV3.)
    head = (
        "| Task | ours | Ours [paper] | dreamer | Dreamer [paper] | TIA [paper] | DenoisedMDP [paper] "
        "| IFactor [paper] |"
    )
    assert head in text
    assert (
        "| Cheetah Run | **520.00 ± 20.00** | **520.57 ± 130.84** | 150.00 ± 50.00 | 144.03 ± 59.20 | "
        "351.91 ± 127.79 | 221.83 ± 41.74 | 248.35 ± 104.87 |"
    ) in text
    assert "| Walker Run | 440.00 ± 40.00 | **437.20 ± 71.80** | **500.00 ± 0.00** |" in text
    # Every paper method beside the agent that reproduces it.
    for agent in ("dreamerv3", "tia", "denoised-mdp", "ifactor"):
        make_run(runs_dir, "NoisyDMC/CheetahRun-diverse-v0", agent, 0, 100.0)
    every, _ = load_runs(runs_dir)
    every_text = render_markdown(build_table("diverse", every, load_reported("table1")))
    every_head = (
        "| Task | ours | Ours [paper] | dreamerv3 | Dreamer [paper] | tia | TIA [paper] | denoised-mdp "
        "| DenoisedMDP [paper] | ifactor | IFactor [paper] | dreamer |"
    )
    assert every_head in every_text
    assert text.index("Cheetah Run") < text.index("Walker Run")  # the paper's row order
    assert "not measured here" in text and "seeds per cell: 3" in text
    latex = render_latex(table)
    assert r"\textbf{520.00 $\pm$ 20.00}" in latex and r"\begin{tabular}{lccccccc}" in latex
    rows = render_csv([table]).splitlines()
    assert "diverse,CheetahRun,ours,measured,520.0000,20.0000,3,1,0,0" in rows
    assert "diverse,CheetahRun,Ours [paper],reported,520.5700,130.8400,3,1,0,0" in rows


def test_cli_aggregates_budgets_and_corrupt_lines(runs_dir: Path, capsys: pytest.CaptureFixture) -> None:
    bad = RunDir.for_run(runs_dir, "NoisyDMC/CheetahRun-diverse-v0", "ours", 1).evals_path
    lines = bad.read_text().splitlines()
    bad.write_text(lines[0] + "\n{broken\n" + lines[1] + "\n")
    make_run(runs_dir / "smoke", "NoisyDMC/CheetahRun-diverse-v0", "ours", 0, 50.0, protocol_name="smoke")
    make_run(runs_dir / "x", "NoisyDMC/CheetahRun-diverse-v0", "ours", 5, 99.0, last_step=200_000)
    assert cli.main([str(runs_dir), "--bootstrap-reps", "300", "--no-probes"]) == 0
    out, err = capsys.readouterr()
    assert "left out: runs short of their budget or unfinished" in err and "at 200000 of 1000000" in err
    assert "| Cheetah Run | **520.00 ± 20.00** |" in out  # without the killed seed 5
    # The report says so too (sweep 15: only stderr did, and a page or file is read without it).
    assert "Left out: runs short of their budget or unfinished" in out and "(at 200000 of 1000000 env steps)" in out
    site = runs_dir.parent / "site"
    assert cli.main([str(runs_dir), "--bootstrap-reps", "30", "--format", "html", "--out", str(site)]) == 0
    page = (site / "index.html").read_text(encoding="utf-8")
    assert "Left out: runs short of their budget or unfinished" in page and "at 200000 of 1000000" in page
    capsys.readouterr()
    assert cli.main([str(runs_dir), "--bootstrap-reps", "300", "--no-probes", "--include-incomplete"]) == 0
    out, err = capsys.readouterr()
    assert f"{bad}:2: corrupt line skipped" in err
    # The smoke-budget run is a table of its own, never mixed into the paper-budget one.
    assert "### diverse envs, budget: 1M steps, eval 10x1000 every 5k" in out
    assert "### diverse envs, budget: 1k steps, eval 2x100 every 500" in out
    assert "reported numbers hidden" in out
    # The killed run (seed 5, stopped at 200k) joins the paper table marked with a dagger:
    # 500, 520, 540, 99 -> mean 414.75, sample std 211.13.
    assert "| Cheetah Run | **414.75 ± 211.13**† |" in out and "stopped before its budget" in out
    assert "| ours | 0.485 |" in out  # seeds 0-2 (rliable needs equal runs per task), hand-computed above
    assert "| dreamer | 0.338 |" in out  # IQM of .1 .15 .2 .5 .5 .5 = mean(.15, .2, .5, .5)
    assert "| dreamer | 0.50 |" in out  # P(ours > dreamer): 1 on cheetah, 0 on walker


def test_cli_empty_folder(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    assert cli.main([str(tmp_path)]) == 1
    assert "no runs found under" in capsys.readouterr().err


def test_leaderboard_reads_probe_files_and_builds_no_agent_or_env(runs_dir: Path, tmp_path: Path) -> None:
    """The run directory is the only contract: probe numbers come from probe.json, and the
    leaderboard's whole code path imports no agent, torch, env or simulator."""
    run = RunDir.for_run(runs_dir, "NoisyDMC/CheetahRun-diverse-v0", "ours", 0)
    run.write_probe({"env_step": 1_000_000, "split": "test", "supported": True, "r2_state_from_s": 0.875})
    (run.root / "checkpoints" / "step_1" / "agent").mkdir(parents=True)
    atomic_write_json(run.pointer_path, {"env_step": 1_000_000, "eval_index": 1, "path": "checkpoints/step_1"})
    code = (
        "import sys\nfrom leaderboard import cli\n"
        f"code = cli.main([{str(runs_dir)!r}, '--bootstrap-reps', '50', '--plots', {str(tmp_path / 'plots')!r}])\n"
        "heavy = ('agents', 'torch', 'gymnasium', 'mujoco', 'dm_control', 'robosuite')\n"
        "heavy = [m for m in heavy if m in sys.modules]\n"
        "print('HEAVY', heavy); sys.exit(code or (3 if heavy else 0))\n"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert "HEAVY []" in result.stdout
    assert (
        "probe NoisyDMC/CheetahRun-diverse-v0 ours seed 0, budget 1M steps, eval 10x1000 every 5k: "
        "r2_state_from_s=0.875" in result.stdout
    )
    assert "probes not available for agent dreamer: no probe.json" in result.stdout
