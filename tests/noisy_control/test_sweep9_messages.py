"""Sweep 9's messages: each error names what the user set, where they set it.

A video folder from ``$NOISY_CONTROL_VIDEO_DIR`` is named as the variable's (unset it or point it
elsewhere), not as the ``video_dir`` keyword nobody passed; ``noisy-control videos prepare`` names
``--procedural-videos``, not the env keyword; ``noisy-probe`` says a PATH that is missing or a file
is so; a render mode that neither the env nor a Gymnasium wrapper of its "rgb_array" gives is refused.
"""

from __future__ import annotations

from pathlib import Path

import pytest

SYNTHETIC = "NoisySynthetic/Dot-diverse-v0"
DMC = "NoisyDMC/CheetahRun-diverse-v0"


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    """The one line of the captured stderr that holds the error (no traceback)."""
    err = capsys.readouterr().err.strip()
    assert "Traceback" not in err, err
    lines = [line for line in err.splitlines() if "error" in line]
    assert len(lines) == 1, err
    return lines[0]


def _exit_code(main, argv: list[str]) -> int:
    """``main(argv)``'s exit status, whether it returns it or argparse exits with it."""
    try:
        return main(argv)
    except SystemExit as leaving:
        return int(leaving.code or 0)


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A clip cache of the test's own, so that nothing reaches the user's."""
    monkeypatch.setenv("NOISY_CONTROL_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.mark.parametrize("kind", ["missing", "file"])
def test_a_video_folder_from_the_env_var_is_named_as_the_env_vars(
    kind: str, tmp_path: Path, cache: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from noisy_control import cli

    folder = tmp_path / "videos"
    if kind == "file":
        folder.write_text("")
    monkeypatch.setenv("NOISY_CONTROL_VIDEO_DIR", str(folder))
    assert _exit_code(cli.main, ["videos", "prepare", "--procedural-videos", "1"]) != 0
    line = _error_line(capsys)
    assert f"NOISY_CONTROL_VIDEO_DIR={folder}: video folder" in line, line
    assert "unset NOISY_CONTROL_VIDEO_DIR" in line and "point it at a folder of videos" in line, line
    assert "video_dir=PATH" not in line, line  # the keyword's way out: not what this user set


def test_a_video_folder_from_the_keyword_keeps_the_keywords_message(
    tmp_path: Path, cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from noisy_control.videos import VideoPool
    from noisy_control.videos.files import VideoSourceError

    monkeypatch.delenv("NOISY_CONTROL_VIDEO_DIR", raising=False)
    with pytest.raises(VideoSourceError) as error:
        VideoPool.create("train", (64, 64), False, video_dir=tmp_path / "missing")
    message = str(error.value)
    assert message.startswith(f"video folder '{tmp_path / 'missing'}' does not exist. Pass video_dir=PATH"), message


@pytest.mark.parametrize("value", ["0", "-3", "1000001", "x"])
def test_prepare_names_the_procedural_videos_flag(
    value: str, cache: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from noisy_control import cli

    monkeypatch.delenv("NOISY_CONTROL_VIDEO_DIR", raising=False)
    assert _exit_code(cli.main, ["videos", "prepare", "--procedural-videos", value]) == 2
    line = _error_line(capsys)
    assert "--procedural-videos takes" in line and value in line, line
    assert "procedural_videos must be" not in line, line


def test_the_env_keyword_keeps_its_own_message(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from noisy_control.videos import VideoPool

    monkeypatch.delenv("NOISY_CONTROL_VIDEO_DIR", raising=False)
    with pytest.raises(ValueError, match=r"procedural_videos must be in \[1, "):
        VideoPool.create("train", (64, 64), False, procedural_pool_size=0)


@pytest.mark.parametrize(("kind", "needle"), [("missing", "does not exist"), ("file", "is a file, not a run folder")])
def test_noisy_probe_says_a_path_is_missing_or_a_file(
    kind: str, needle: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from leaderboard import probe_cli

    path = tmp_path / "run"
    if kind == "file":
        path.write_text("{}")
    assert _exit_code(probe_cli.main, [str(path)]) != 0
    line = _error_line(capsys)
    assert f"PATH {path} {needle}" in line, line
    assert "agent_config.json" not in line, line


@pytest.mark.parametrize("env_id", [SYNTHETIC, DMC])
def test_a_render_mode_no_wrapper_can_give_is_refused_at_make_time(env_id: str) -> None:
    """The "human" and "rgb_array_list" modes are Gymnasium's own wrappers over "rgb_array" (HumanRendering,
    RenderCollection) and stay allowed; a mode none gives is refused, naming it."""
    import gymnasium as gym

    with pytest.raises(ValueError, match="render_mode") as error:
        gym.make(env_id, render_mode="ansi")
    message = str(error.value)
    assert "\n" not in message and "'ansi'" in message and "rgb_array" in message, message


@pytest.mark.parametrize("env_id", [SYNTHETIC, DMC])
@pytest.mark.parametrize("mode", [None, "rgb_array"])
def test_the_allowed_render_modes_still_make_the_env(env_id: str, mode: str | None) -> None:
    import gymnasium as gym

    env = gym.make(env_id, render_mode=mode)
    try:
        assert env.render_mode == env.unwrapped.render_mode == mode
        assert env.metadata["render_modes"] == ["rgb_array"] and env.metadata["render_fps"] > 0
    finally:
        env.close()
