"""The envs' keywords, video folders and classes, and ``noisy-control videos prepare`` refuse bad
input in one line naming the keyword or the folder (issue 37): an axis of the wrong kind, a class
outside its split folder or linked into the other split, a size no env uses."""

from __future__ import annotations

from pathlib import Path

import pytest

DMC = "NoisyDMC/CheetahRun-diverse-v0"


@pytest.mark.parametrize(
    ("keywords", "needle"),
    [
        ({"camera_noise": "static"}, "camera_noise='static' is a mode"),
        ({"colour_noise": "dynamic"}, "colour_noise='dynamic' is a mode"),
        ({"camera_mode": 0}, "camera_mode"),
        ({"jitter_mode": False}, "jitter_mode"),
        ({"sensor_noise": False}, "sensor_noise"),
        ({"camera_noise": "np.array([0.1, 0.2])"}, "camera_noise"),
        ({"camera_mode": "np.array(['static', 'dynamic'])"}, "camera_mode"),
    ],
)
def test_an_axis_keyword_of_the_wrong_kind_is_refused_not_taken_as_off(keywords: dict, needle: str) -> None:
    import gymnasium as gym
    import numpy as np

    keywords = {
        k: eval(v, {"np": np}) if isinstance(v, str) and v.startswith("np.") else v for k, v in keywords.items()
    }
    with pytest.raises(ValueError, match="NoisyDMCEnv") as error:
        gym.make(DMC, **keywords)
    assert needle in str(error.value) and "truth value" not in str(error.value)


def test_an_axis_at_its_default_stays_out_of_the_record() -> None:
    import gymnasium as gym
    import numpy as np

    env = gym.make(DMC, camera_noise=np.float64(0.0), colour_noise=0, jitter_mode="static")
    try:
        assert not {"camera_noise", "colour_noise", "jitter_mode"} & set(env.unwrapped._init_kwargs)
    finally:
        env.close()


@pytest.mark.parametrize(
    ("env_id", "keywords", "needle"),
    [
        ("NoisyDMC/CheetahRun-noiseless-v0", {"uniform_video": 5}, "uniform_video pick(s) the background videos"),
        ("NoisyDMC/CheetahRun-noiseless-v0", {"video_dir": "/nonexistent"}, "this noiseless setup shows none"),
        ("NoisyDMC/CheetahRun-noiseless-v0", {"procedural_videos": 3}, "procedural_videos pick(s)"),
        ("NoisyDMC/CheetahRun-noiseless-v0", {"video_classes": ["a"]}, "video_classes pick(s)"),
        (DMC, {"uniform_video": 3}, "the diverse variant draws a clip per episode"),
        (DMC, {"camera_mode": "dynamic"}, "camera_mode='dynamic' says how camera noise moves, but camera_noise is 0"),
        (DMC, {"sensor_mode": "dynamic", "sensor_noise": 0}, "sensor_noise is 0"),
    ],
)
def test_a_keyword_that_would_change_nothing_is_refused_not_recorded(env_id: str, keywords: dict, needle: str) -> None:
    """Recorded, such keywords labelled a run's row ([uniform_video=5]) that showed what runs without them show."""
    import gymnasium as gym

    with pytest.raises(ValueError, match="NoisyDMCEnv") as error:
        gym.make(env_id, **keywords)
    assert needle in str(error.value)


@pytest.mark.parametrize(
    ("env_id", "keywords", "needle"),
    [
        (DMC, {"variant": "noiseless"}, "stands for variant='diverse'"),
        (DMC, {"domain": "walker", "task": "run"}, "stands for domain='cheetah'"),
        ("NoisyDMC/WalkerRun-diverse-v0", {"task": "walk"}, "stands for task='run'"),
        ("NoisyDMC/CheetahRun-distracting-hard-v0", {"camera_noise": 0.1}, "stands for camera_noise='hard'"),
        ("NoisySynthetic/Dot-noiseless-v0", {"variant": "diverse"}, "stands for variant='noiseless'"),
    ],
)
def test_make_refuses_keywords_that_contradict_the_id(env_id: str, keywords: dict, needle: str) -> None:
    """gymnasium.make(ID, variant=...) used to build another setup under the ID's name, so its
    results (env.spec.id) were filed as the ID's."""
    import gymnasium as gym

    with pytest.raises(ValueError, match=needle) as error:
        gym.make(env_id, **keywords)
    assert "noisy-control list" in str(error.value)
    assert gym.make(env_id, **{k: v for k, v in keywords.items() if k == "size"}).spec.id == env_id


def test_make_takes_a_levels_strength_for_its_name() -> None:
    import gymnasium as gym

    env = gym.make("NoisyDMC/CheetahRun-distracting-easy-v0", camera_noise=0.1, render_quality="fast")
    assert env.unwrapped.noise_setup()["axes"]["camera"]["strength"] == 0.1
    env.close()


def test_robodesk_refuses_video_keywords_without_a_tv_video() -> None:
    import gymnasium as gym

    with pytest.raises(ValueError, match="NoisyRoboDeskEnv: video_dir pick"):
        gym.make("NoisyRoboDesk/TVGreen-noiseless-v0", video_dir="/nonexistent")


def _kinetics(root: Path) -> Path:
    """Kinetics-shaped folders with empty video files (listing them decodes nothing)."""
    for split in ("train", "val"):
        for name in ("driving_car", "other"):
            (root / split / name).mkdir(parents=True)
            (root / split / name / f"{split}_{name}.mp4").write_bytes(b"")
    return root


@pytest.mark.parametrize("escape", ["../val/driving_car", "ABSOLUTE", "..", "driving_car/../../val/driving_car"])
def test_a_video_class_must_stay_inside_its_split_folder(escape: str, tmp_path: Path) -> None:
    from noisy_control.videos import VideoSourceError
    from noisy_control.videos.files import list_video_files

    root = _kinetics(tmp_path / "k400")
    escape = escape.replace("ABSOLUTE", str(root / "val" / "driving_car"))
    with pytest.raises(VideoSourceError, match="not a class folder name"):
        list_video_files(root, "train", [escape])
    assert [p.name for p in list_video_files(root, "train", ["driving_car"])] == ["train_driving_car.mp4"]


@pytest.mark.parametrize("linked", ["class folder", "clip"])
def test_a_link_into_the_test_split_is_refused(linked: str, tmp_path: Path) -> None:
    """The sweep's case: ``train/leak -> ../val/driving_car`` gave training the test videos."""
    from noisy_control.videos import VideoSourceError
    from noisy_control.videos.files import list_video_files

    root = _kinetics(tmp_path / "k400")
    if linked == "class folder":
        (root / "train" / "leak").symlink_to(root / "val" / "driving_car")
        classes = ["leak"]
    else:
        (root / "train" / "other" / "leak.mp4").symlink_to(root / "val" / "other" / "val_other.mp4")
        classes = ["other"]
    with pytest.raises(VideoSourceError, match="leads into the 'test' split's folder"):
        list_video_files(root, "train", classes)
    assert [p.name for p in list_video_files(root, "test", ["driving_car"])] == ["val_driving_car.mp4"]


def test_a_video_class_named_twice_is_refused(tmp_path: Path) -> None:
    import gymnasium as gym

    from noisy_control.videos import VideoSourceError
    from noisy_control.videos.files import list_video_files

    root = _kinetics(tmp_path / "k400")
    with pytest.raises(VideoSourceError, match="more than once"):
        list_video_files(root, "train", ["other", "other"])
    with pytest.raises(ValueError, match="video_classes names 'other' more than once"):
        gym.make(DMC, video_dir=str(root), video_classes=["other", "other"])


def test_a_video_dir_that_is_a_file_or_an_unknown_users_home_is_one_clear_error(tmp_path: Path) -> None:
    import gymnasium as gym

    from noisy_control.videos import VideoSourceError
    from noisy_control.videos.files import list_video_files

    (tmp_path / "file.mp4").write_bytes(b"")
    with pytest.raises(VideoSourceError, match="is a file, not a folder"):
        list_video_files(tmp_path / "file.mp4", "train")
    with pytest.raises(VideoSourceError, match="names no user's home folder"):
        list_video_files("~no_such_user_37/videos", "train")
    with pytest.raises(ValueError, match="video_dir='~no_such_user_37/videos'"):
        gym.make(DMC, video_dir="~no_such_user_37/videos")


@pytest.mark.parametrize("size", ["0", "-3", "481", "100000"])
def test_videos_prepare_refuses_a_size_no_env_uses_before_building_anything(
    size: str, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    from noisy_control import cli, videos

    built = []
    monkeypatch.setattr(videos.VideoPool, "create", lambda *a, **k: built.append(a) or pytest.fail("built"))
    with pytest.raises(SystemExit) as exit_info:
        cli.main(["videos", "prepare", "--size", size])
    assert exit_info.value.code == 2 and not built
    err = capsys.readouterr().err
    assert "--size takes 1 to 480 pixels" in err and "MB" in err, err


def test_a_video_pool_of_a_size_no_env_uses_is_refused() -> None:
    from noisy_control.videos import VideoPool

    with pytest.raises(ValueError, match=r"video size must be in \[1, 480\]"):
        VideoPool.create("train", (4096, 4096), False)


@pytest.mark.parametrize("keyword", ["flicker", "light_swing", "camera_jitter", "button_noise"])
def test_robodesk_strengths_have_an_upper_bound(keyword: str) -> None:
    import gymnasium as gym

    with pytest.raises(ValueError, match=f"{keyword} must be a finite number in"):
        gym.make("NoisyRoboDesk/TVGreen-diverse-v0", **{keyword: 1e6})
    gym.make("NoisyRoboDesk/TVGreen-diverse-v0", **{keyword: 10.0}).close()
