"""Table-5 figures are named by what ran (issue 37): scripts/table5_figures.py wrote
``table5_Dot.png`` for Dot-diverse and then for Dot-noiseless over it, and drew two runs of one
agent and seed with different env keywords as two rows both labelled ``ours``."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.benchmarks import load_script
from support.script_checks import one_line_error

from noisy_control.fileio import read_json


def _run(out: Path, env_id: str, agent: str = "ours", env_kwargs: dict | None = None) -> Path:
    """A finished run of seed 0 under ``out`` (its config with ``env_kwargs``, if given)."""
    from support.rundirs import make_run

    from noisy_control.fileio import atomic_write_json

    run = make_run(out, env_id, agent, 0, 1.0)
    run.write_status("done")
    if env_kwargs is not None:
        atomic_write_json(run.config_path, {**read_json(run.config_path), "env_kwargs": env_kwargs})
    return run.root


def _drawn(capsys: pytest.CaptureFixture[str]) -> dict[str, str]:
    """file name -> what its "wrote" line says of it."""
    lines = [line for line in capsys.readouterr().err.splitlines() if line.startswith("wrote ")]
    return {Path(line.split()[1]).name: line.split(" ", 2)[2] for line in lines}


def test_two_variants_of_one_task_are_two_files_named_by_variant(
    tmp_path: Path, fake_episode: None, capsys: pytest.CaptureFixture[str]
) -> None:
    table5 = load_script("table5_figures")
    runs, figures = tmp_path / "runs", tmp_path / "figures"
    _run(runs, "NoisySynthetic/Dot-diverse-v0")
    _run(runs, "NoisySynthetic/Dot-noiseless-v0")
    assert table5.main([str(runs), "--out", str(figures), "--steps", "1"]) == 0
    # The paper's variant keeps the name docs/agents.md links (table5_CheetahRun.png and so on).
    assert sorted(path.name for path in figures.iterdir()) == ["table5_Dot-noiseless.png", "table5_Dot.png"]
    drawn = _drawn(capsys)
    assert drawn["table5_Dot.png"] == "(NoisySynthetic/Dot-diverse-v0, 1 agents)"
    assert drawn["table5_Dot-noiseless.png"] == "(NoisySynthetic/Dot-noiseless-v0, 1 agents)"


def test_two_setups_of_one_agent_and_seed_are_two_figures_not_two_rows_labelled_alike(
    tmp_path: Path, fake_episode: None, capsys: pytest.CaptureFixture[str]
) -> None:
    table5 = load_script("table5_figures")
    runs, figures = tmp_path / "runs", tmp_path / "figures"
    _run(runs / "plain", "NoisySynthetic/Dot-diverse-v0", env_kwargs={})
    _run(runs / "none", "NoisySynthetic/Dot-diverse-v0", env_kwargs={"num_distractors": 0})
    assert table5.main([str(runs), "--out", str(figures), "--steps", "1"]) == 0
    drawn = _drawn(capsys)
    assert drawn == {
        "table5_Dot.png": "(NoisySynthetic/Dot-diverse-v0, 1 agents)",
        "table5_Dot_num_distractors=0.png": "(NoisySynthetic/Dot-diverse-v0 [num_distractors=0], 1 agents)",
    }
    assert sorted(path.name for path in figures.iterdir()) == sorted(drawn)


def test_one_setup_per_task_keeps_the_plain_name_whatever_its_keywords(
    tmp_path: Path, fake_episode: None, capsys: pytest.CaptureFixture[str]
) -> None:
    """The paper's set (render_quality=fast on every run) is drawn to the names the docs link."""
    table5 = load_script("table5_figures")
    runs, figures = tmp_path / "runs", tmp_path / "figures"
    _run(runs, "NoisySynthetic/Dot-diverse-v0", env_kwargs={"num_distractors": 2})
    _run(runs, "NoisySynthetic/Dot-diverse-v0", agent="tia", env_kwargs={"num_distractors": 2})
    assert table5.main([str(runs), "--out", str(figures), "--steps", "1"]) == 0
    assert _drawn(capsys) == {"table5_Dot.png": "(NoisySynthetic/Dot-diverse-v0 [num_distractors=2], 2 agents)"}


def test_two_runs_of_one_agent_in_one_figure_are_refused_naming_both(
    tmp_path: Path, fake_episode: None, capsys: pytest.CaptureFixture[str]
) -> None:
    table5 = load_script("table5_figures")
    runs, figures = tmp_path / "runs", tmp_path / "figures"
    first = _run(runs / "a", "NoisySynthetic/Dot-diverse-v0")
    second = _run(runs / "b", "NoisySynthetic/Dot-diverse-v0")
    assert table5.main([str(runs), "--out", str(figures), "--steps", "1"]) == 2
    one_line_error(capsys, str(first), str(second), "both ours seed 0", "give a folder that holds one of them")
    assert not figures.exists()


def test_figure_names() -> None:
    name = load_script("table5_figures").figure_name
    assert name("NoisyDMC/CheetahRun-diverse-v0") == "table5_CheetahRun.png"
    assert name("NoisyDMC/CheetahRun-distracting-easy-v0") == "table5_CheetahRun-distracting-easy.png"
    assert name("NoisySynthetic/Dot-diverse-v0", "camera_noise=0.1, num_distractors=0") == (
        "table5_Dot_camera_noise=0.1-num_distractors=0.png"
    )
    assert name("NoisySynthetic/Dot-diverse-v0", 'video_classes=["a/b"]') == "table5_Dot_video_classes=-a-b.png"
    long = name("NoisySynthetic/Dot-diverse-v0", "x=" + "9" * 200)
    assert len(long) < 100 and "/" not in long


def test_a_link_where_a_figure_goes_is_refused_in_one_line(
    tmp_path: Path, fake_episode: None, capsys: pytest.CaptureFixture[str]
) -> None:
    table5 = load_script("table5_figures")
    runs, figures = tmp_path / "runs", tmp_path / "figures"
    _run(runs, "NoisySynthetic/Dot-noiseless-v0")
    figures.mkdir()
    (tmp_path / "precious.txt").write_text("precious")
    (figures / "table5_Dot-noiseless.png").symlink_to(tmp_path / "precious.txt")
    assert table5.main([str(runs), "--out", str(figures), "--steps", "1"]) == 2
    one_line_error(capsys, f"--out {figures}", "table5_Dot-noiseless.png: not a regular file (a link)")
    assert (tmp_path / "precious.txt").read_text() == "precious"


@pytest.mark.parametrize("where", ["link", "in a run"])
def test_an_out_folder_through_a_link_or_in_a_run_is_refused_in_one_line(
    where: str, tmp_path: Path, fake_episode: None, capsys: pytest.CaptureFixture[str]
) -> None:
    """Sweep 11: the figures went where an --out link led, or into a run folder the tables read."""
    table5 = load_script("table5_figures")
    runs = tmp_path / "runs"
    run = _run(runs, "NoisySynthetic/Dot-noiseless-v0")
    if where == "link":
        (tmp_path / "victim").mkdir()
        out = tmp_path / "figures"
        out.symlink_to(tmp_path / "victim")
        needle = f"--out {out} is a link; give the folder itself"
    else:
        out, needle = run, f"--out {run}: in the run folder {run}"
    assert table5.main([str(runs), "--out", str(out), "--steps", "1"]) == 2
    one_line_error(capsys, needle)
    assert not list((tmp_path / "victim").glob("*.png")) and not list(run.glob("table5_*.png"))
