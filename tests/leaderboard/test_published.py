"""DreamerV3's published DMC-from-pixels curves: the shipped CSV and its reader, the script that
derives it, the ``--published`` column and the reference line in the learning curves."""

from __future__ import annotations

import csv
import gzip
import json
from importlib import resources
from pathlib import Path

import matplotlib.pyplot as plt
import pytest
from support.benchmarks import load_script
from support.rundirs import make_run

from leaderboard import cli, published
from leaderboard.plots import curves_figure
from leaderboard.published import published_curve, published_mean_at
from leaderboard.records import load_runs
from noisy_control.registry import list_ids

ROOT = Path(__file__).resolve().parents[2]
CHEETAH = "NoisyDMC/CheetahRun-diverse-v0"


def test_the_shipped_table_at_a_table_step() -> None:
    curve = published_curve("CheetahRun")
    assert curve is not None and curve.env_step[0] == 10_000
    # The CSV's row, and an independent reference computed from the same scores/ (1 decimal).
    assert (curve.seeds[0], curve.mean[0], curve.std[0], curve.min[0], curve.max[0]) == (10, 16.28, 5.17, 10.64, 29.58)
    at_100k = list(curve.env_step).index(100_000)
    reference = (336.6, 51.4, 271.4, 450.4)
    assert [round(float(a[at_100k]), 1) for a in (curve.mean, curve.std, curve.min, curve.max)] == list(reference)
    assert published_mean_at(CHEETAH, 100_000) == 336.64  # an env ID names its task
    assert round(published_mean_at("CartpoleSwingup", 10_000), 1) == 82.1
    assert published_mean_at("CartpoleSwingup", 10_000, method="drqv2") is None  # logged every 20k


def test_between_table_steps_the_mean_is_interpolated_and_outside_it_is_none() -> None:
    assert published_mean_at("CheetahRun", 15_000) == pytest.approx((16.28 + 128.57) / 2)
    assert published_mean_at("CheetahRun", 110_000) == pytest.approx(336.64 + (389.99 - 336.64) / 5)
    assert published_mean_at("CheetahRun", 5_000) is None  # before the first step
    assert published_mean_at("CheetahRun", 1_000_000) is None  # DreamerV3's runs stop short of 1M
    assert published_mean_at("NoSuchTask", 50_000) is None
    assert published_mean_at("NoisySynthetic/Dot-diverse-v0", 50_000) is None
    assert published_curve("NoisyDMC/NoSuchTask-diverse-v0") is None


def test_every_task_is_ours_and_the_source_is_named() -> None:
    ours = {env_id.split("/")[1].split("-")[0] for env_id in list_ids() if env_id.startswith("NoisyDMC/")}
    text = resources.files("leaderboard").joinpath(published.DATA).read_text(encoding="utf-8")
    rows = list(csv.DictReader(text.splitlines()))
    assert {r["method"] for r in rows} == {"dreamerv3", "drqv2", "curl"}
    assert {r["task"] for r in rows} <= ours and "BallInCupCatch" in {r["task"] for r in rows}
    source = published.source()
    assert "dreamerv3" in source["source"] and "scores/" in source["source"]
    assert source["setting"] == "DMC from pixels, noiseless" and len(source["commit"]) == 40
    # Hatch's wheel ships the leaderboard package whole, its data files included.
    wheel = (ROOT / "pyproject.toml").read_text().split("[tool.hatch.build.targets.wheel]", 1)[1]
    assert '"leaderboard"' in wheel.split("\n[", 1)[0]


def test_the_script_bins_each_seed_then_averages_seeds(tmp_path: Path) -> None:
    task = {"task": "dmc_ball_in_cup_catch", "method": "dreamerv3"}
    records = [  # seed 0: 15 near 10k, 999 near 20k; seed 1: 40, 60, and alone at 30k
        task | {"seed": 0, "xs": [9000, 9002, 15001], "ys": [10, 20, 999]},
        task | {"seed": 1, "xs": [10000, 20000, 30000], "ys": [40, 60, 70]},
    ]
    scores = tmp_path / "scores"
    scores.mkdir()
    with gzip.open(scores / "dmc_vision-dreamerv3.json.gz", "wt", encoding="utf-8") as handle:
        json.dump(records, handle)
    out = tmp_path / "out" / "dmc_vision.csv"
    script = load_script("published_curves")
    assert script.main(["--scores", str(tmp_path), "--out", str(out), "--methods", "dreamerv3", "--commit", "abc"]) == 0
    rows = list(csv.DictReader(out.read_text().splitlines()))
    # 10k: seeds 15 and 40 -> mean 27.5, population std 12.5; 20k: 999 and 60 -> 529.5 +- 469.5;
    # 30k: only seed 1 reaches it, so no row.
    assert rows == [
        {"method": "dreamerv3", "task": "BallInCupCatch", "env_step": "10000", "seeds": "2", "mean": "27.50",
         "std": "12.50", "min_seed": "15.00", "max_seed": "40.00"},
        {"method": "dreamerv3", "task": "BallInCupCatch", "env_step": "20000", "seeds": "2", "mean": "529.50",
         "std": "469.50", "min_seed": "60.00", "max_seed": "999.00"},
    ]  # fmt: skip
    sidecar = json.loads(out.with_suffix(".json").read_text())
    assert sidecar["commit"] == "abc" and sidecar["setting"] == "DMC from pixels, noiseless"


@pytest.fixture
def runs_dir(tmp_path: Path) -> Path:
    runs = tmp_path / "runs"
    for seed, final in enumerate((300.0, 320.0)):  # quick protocol: evaluated at 50k and 100k
        make_run(runs, CHEETAH, "ours", seed, final, protocol_name="quick")
    make_run(runs, "NoisySynthetic/Dot-diverse-v0", "ours", 0, 5.0, protocol_name="quick")
    return runs


def test_the_published_column_beside_a_noisydmc_task(runs_dir: Path, capsys: pytest.CaptureFixture) -> None:
    assert cli.main([str(runs_dir), "--no-aggregates", "--no-probes"]) == 0
    assert published.COLUMN not in capsys.readouterr().out  # only with the flag
    assert cli.main([str(runs_dir), "--published", "--no-aggregates", "--no-probes"]) == 0
    out = capsys.readouterr().out
    assert f"| Task | ours | {published.COLUMN} |" in out
    assert "| Cheetah Run | 310.00 ± 14.14 | 336.64 |" in out  # the published mean at 100k
    assert "| Dot | 5.00 ± 0.00 | – |" in out  # a task without published data
    assert "noiseless" in out and "not measured here" in out
    assert cli.main([str(runs_dir), "--published", "--format", "csv"]) == 0
    assert "CheetahRun,DreamerV3 published (noiseless),published,336.6400,,10," in capsys.readouterr().out


@pytest.mark.parametrize("where", ["protocol", "env_kwargs"])
def test_no_published_mean_beside_runs_of_other_episode_lengths(
    tmp_path: Path, capsys: pytest.CaptureFixture, where: str
) -> None:
    """DreamerV3's returns are over 1000-step episodes: a run of 100-step ones has no match."""
    run = make_run(tmp_path, CHEETAH, "ours", 0, 13.0, protocol_name="quick")
    config = run.read_config()
    if where == "protocol":
        config["protocol"]["episode_steps"] = 100
    else:
        config["env_kwargs"] = {"episode_length": 100}
    run.config_path.write_text(json.dumps(config))
    assert cli.main([str(tmp_path), "--published", "--no-aggregates", "--no-probes"]) == 0
    out = capsys.readouterr().out
    assert "336.64" not in out and "where a run's episodes are not its 1000 env steps" in out


def test_the_curves_draw_the_reference_over_the_plotted_steps(runs_dir: Path, tmp_path: Path) -> None:
    runs, _ = load_runs(runs_dir)
    fig = curves_figure(runs, "diverse")
    try:
        by_title = {ax.get_title(): ax for ax in fig.axes}
        lines = [line for line in by_title[CHEETAH].get_lines() if line.get_label() == published.LABEL]
        assert len(lines) == 1 and lines[0].get_linestyle() == "--"
        xs, ys = lines[0].get_data()
        assert (xs.min(), xs.max()) == (50_000, 100_000) and ys[-1] == 336.64
        dot = by_title["NoisySynthetic/Dot-diverse-v0"]
        assert published.LABEL not in [line.get_label() for line in dot.get_lines()]
    finally:
        plt.close(fig)
    # The page's SVG curves carry it too (matplotlib writes each text as a comment).
    assert cli.main([str(runs_dir), "--format", "html", "--out", str(tmp_path / "site"), "--no-aggregates"]) == 0
    assert published.LABEL in (tmp_path / "site" / "assets" / "curves_0.svg").read_text(encoding="utf-8")
