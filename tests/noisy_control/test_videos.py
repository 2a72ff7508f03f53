"""Video sources: procedural default, real files decoded with OpenCV, splits and the cache."""

from __future__ import annotations

from pathlib import Path

import cv2
import gymnasium as gym
import numpy as np
import pytest
from support.videos import davis_folder, kinetics_folder, write_video

from noisy_control.videos import VideoPool, VideoSourceError, files, procedural
from noisy_control.videos.pool import SPLIT_SALT, LazyClip


def test_procedural_clips_look_like_footage_not_noise() -> None:
    clip = procedural.generate_clip((1, 2), (64, 64), length=60).astype(np.float32) / 255
    assert clip.shape == (60, 64, 64)
    assert 0.2 < clip.mean() < 0.7 and clip.std() > 0.08  # brightness like real footage
    frame = clip[30]
    neighbour = np.corrcoef(frame[:, :-1].ravel(), frame[:, 1:].ravel())[0, 1]
    assert neighbour > 0.6  # spatially smooth: white noise would give ~0
    consecutive = np.corrcoef(clip[30].ravel(), clip[31].ravel())[0, 1]
    assert 0.5 < consecutive < 0.9999  # moves, but smoothly
    assert np.abs(clip[59] - clip[0]).mean() > 0.02  # not static


def test_procedural_is_seeded_and_colour_works() -> None:
    np.testing.assert_array_equal(procedural.generate_clip(3, (32, 32), 5), procedural.generate_clip(3, (32, 32), 5))
    assert not np.array_equal(procedural.generate_clip(3, (32, 32), 5), procedural.generate_clip(4, (32, 32), 5))
    colour = procedural.generate_clip(3, (32, 48), 5, color=True)
    assert colour.shape == (5, 32, 48, 3) and colour.dtype == np.uint8


def test_procedural_train_and_test_pools_are_disjoint() -> None:
    train = VideoPool.create("train", (32, 32), color=False, procedural_pool_size=6)
    test = VideoPool.create("test", (32, 32), color=False, procedural_pool_size=6)
    train_frames = {train.clip(i)[0].tobytes() for i in range(6)}
    test_frames = {test.clip(i)[0].tobytes() for i in range(6)}
    assert len(train_frames) == 6 and len(test_frames) == 6 and not train_frames & test_frames


def test_kinetics_layout_uses_train_and_val(tmp_path: Path) -> None:
    root = kinetics_folder(tmp_path / "k400", per_split=2)
    train = VideoPool.create("train", (16, 16), False, video_dir=root, progress=False)
    test = VideoPool.create("test", (16, 16), False, video_dir=root, progress=False)
    assert len(train) == len(test) == 2
    assert {c.path.parent.parent.name for c in train._clips} == {"train"}
    assert {c.path.parent.parent.name for c in test._clips} == {"val"}
    assert train.clip(0).shape == (12, 16, 16)


def test_kinetics_class_keyword_and_missing_class(tmp_path: Path) -> None:
    root = kinetics_folder(tmp_path / "k400", per_split=1, class_name="driving car")
    assert len(VideoPool.create("train", (16, 16), False, video_dir=root, progress=False)) == 1
    with pytest.raises(VideoSourceError, match="driving car"):
        VideoPool.create("train", (16, 16), False, video_dir=root, classes=["skiing"], progress=False)


def test_classes_a_layout_cannot_apply_are_refused_not_recorded(tmp_path: Path) -> None:
    """A flat folder (or train/ without val/) is split by file name: classes there were recorded in
    the noise setup and ignored; a named class absent beside a present one was dropped unsaid."""
    for index in range(3):
        write_video(tmp_path / "flat" / f"clip_{index}.mp4", frames=3, seed=index)
    with pytest.raises(VideoSourceError, match="picks class folders"):
        files.list_video_files(tmp_path / "flat", "train", ["driving_car"])
    half = tmp_path / "half"
    for name in ("driving_car", "dancing"):
        write_video(half / "train" / name / "a.mp4", frames=3, seed=1)
    with pytest.raises(VideoSourceError, match="has no val/"):
        files.list_video_files(half, "train", ["driving_car"])
    root = kinetics_folder(tmp_path / "k400", per_split=1, class_name="driving car")
    with pytest.raises(VideoSourceError, match=r"\['skiing'\] have no folder"):
        files.list_video_files(root, "train", ["driving car", "skiing"])


def test_flat_folder_split_by_stable_name_hash(tmp_path: Path) -> None:
    for index in range(20):
        write_video(tmp_path / "flat" / f"clip_{index}.mp4", frames=3, seed=index)
    paths = {split: files.list_video_files(tmp_path / "flat", split) for split in ("train", "test")}
    assert paths["train"] and paths["test"] and not set(paths["train"]) & set(paths["test"])
    assert len(paths["train"]) + len(paths["test"]) == 20
    assert paths == {split: files.list_video_files(tmp_path / "flat", split) for split in ("train", "test")}


def test_decode_matches_opencv_and_colour_order(tmp_path: Path) -> None:
    path = write_video(tmp_path / "a.mp4", frames=4, size=(32, 32))
    grey, rgb = files.decode_clip(path, (32, 32), False), files.decode_clip(path, (32, 32), True)
    capture = cv2.VideoCapture(str(path))
    _, first = capture.read()
    np.testing.assert_array_equal(grey[0], cv2.cvtColor(first, cv2.COLOR_BGR2GRAY))
    np.testing.assert_array_equal(rgb[0], first[..., ::-1])


def test_cache_decodes_once(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    root = kinetics_folder(tmp_path / "k400", per_split=2)
    calls = []
    real = files.decode_clip
    monkeypatch.setattr(files, "decode_clip", lambda *a, **k: calls.append(a[0]) or real(*a, **k))
    first = VideoPool.create("train", (16, 16), False, video_dir=root, progress=False)
    assert len(calls) == 2
    second = VideoPool.create("train", (16, 16), False, video_dir=root, progress=False)
    np.testing.assert_array_equal(first.clip(1), second.clip(1))
    assert len(calls) == 2  # served from the .npy cache


def test_unreadable_files_are_skipped_with_a_warning(tmp_path: Path) -> None:
    root = kinetics_folder(tmp_path / "k400", per_split=1)
    (root / "train" / "driving_car" / "broken.mp4").write_bytes(b"not a video")
    with pytest.warns(UserWarning, match="broken.mp4"):
        pool = VideoPool.create("train", (16, 16), False, video_dir=root, progress=False)
    assert len(pool) == 1


def test_folder_of_unreadable_files_is_an_error(tmp_path: Path) -> None:
    folder = tmp_path / "bad" / "train" / "driving_car"
    folder.mkdir(parents=True)
    (tmp_path / "bad" / "val").mkdir()
    (folder / "x.mp4").write_bytes(b"junk")
    with pytest.warns(UserWarning), pytest.raises(VideoSourceError, match="NOISY_CONTROL_VIDEO_DIR"):
        VideoPool.create("train", (16, 16), False, video_dir=tmp_path / "bad", progress=False)


@pytest.mark.parametrize("make_folder", [lambda p: p / "missing", lambda p: p])
def test_missing_or_empty_video_dir_names_the_fix(tmp_path: Path, make_folder) -> None:
    with pytest.raises(VideoSourceError, match="noisy-control videos prepare"):
        gym.make("NoisyDMC/CheetahRun-diverse-v0", video_dir=str(make_folder(tmp_path)))


def test_env_var_selects_video_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    root = kinetics_folder(tmp_path / "k400", per_split=1)
    monkeypatch.setenv("NOISY_CONTROL_VIDEO_DIR", str(root))
    env = gym.make("NoisyDMC/CheetahRun-diverse-v0")
    assert env.unwrapped.noise_setup()["videos"]["source"] == str(root)


def test_short_clip_loops_through_an_episode(tmp_path: Path) -> None:
    root = kinetics_folder(tmp_path / "k400", per_split=1, frames=5)
    env = gym.make("NoisyDMC/CheetahRun-diverse-v0", video_dir=str(root), action_repeat=1).unwrapped
    env.reset(seed=0)
    shown = []
    for _ in range(12):
        env.step(np.zeros(6, np.float32))
        shown.append(env.background.current_frame().copy())
    for index in range(7):
        np.testing.assert_array_equal(shown[index], shown[index + 5])


def test_prepare_command_fills_the_cache(tmp_path: Path) -> None:
    from noisy_control.cli import main

    root = kinetics_folder(tmp_path / "k400", per_split=1)
    assert main(["videos", "prepare", "--video-dir", str(root), "--size", "16"]) == 0
    assert main(["videos", "prepare", "--video-dir", str(tmp_path / "nowhere")]) == 2


def test_empty_cache_file_is_rebuilt(tmp_path: Path) -> None:
    from noisy_control.videos.cache import ClipCache, ClipShape

    cache = ClipCache(tmp_path)
    cache.path("k").parent.mkdir(parents=True, exist_ok=True)
    cache.path("k").write_bytes(b"")  # e.g. a full disk truncated it
    shape = ClipShape((3,), (2, 2))
    np.testing.assert_array_equal(cache.get("k", lambda: np.ones((2, 3), np.uint8), shape), np.ones((2, 3)))


def test_a_first_use_draws_only_the_frames_shown_and_caches_the_whole_clip(tmp_path, monkeypatch) -> None:
    """A procedural clip's first use is a LazyClip: frames drawn in any order equal the eagerly
    generated clip's, and once every frame is drawn the clip is cached like any other."""
    monkeypatch.setenv("NOISY_CONTROL_CACHE_DIR", str(tmp_path))
    pool = VideoPool.create("train", (32, 32), color=False, procedural_pool_size=3)
    lazy = pool.clip(1)
    assert isinstance(lazy, LazyClip) and lazy.frames_drawn == 0 and lazy.shape == (300, 32, 32)
    eager = procedural.generate_clip((SPLIT_SALT["train"], 1), (32, 32), 300)
    for index in (7, 299, 0, -1):
        np.testing.assert_array_equal(lazy[index], eager[index])
    assert lazy.frames_drawn == 3 and pool.clip(1) is lazy  # the same object until it is complete
    assert not list(tmp_path.rglob("*.npy"))
    np.testing.assert_array_equal(lazy[:], eager)  # any other indexing draws the rest
    cached = pool.clip(1)
    assert isinstance(cached, np.ndarray) and not cached.flags.writeable
    np.testing.assert_array_equal(cached, eager)
    assert len(list(tmp_path.rglob("*.npy"))) == 1


def test_a_cold_reset_draws_one_frame_not_the_clip(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("NOISY_CONTROL_CACHE_DIR", str(tmp_path))
    env = gym.make("NoisyDMC/CartpoleBalance-diverse-v0", render_quality="fast")
    env.reset(seed=0)
    background = env.unwrapped.background
    assert isinstance(background._clip, LazyClip) and background._clip.frames_drawn <= 2
    env.close()


def test_davis_layout_is_split_as_the_distracting_control_suite_splits_it(tmp_path: Path) -> None:
    # two train sequences, one validation sequence, and a folder DAVIS 2017 does not list
    root = davis_folder(tmp_path / "DAVIS", {"bear": 6, "boat": 4, "blackswan": 5, "not-davis": 3})
    train = VideoPool.create("train", (16, 16), False, video_dir=root, progress=False)
    test = VideoPool.create("test", (16, 16), True, video_dir=root, progress=False)
    assert sorted(c.path.name for c in train._clips) == ["bear", "boat"]
    assert [c.path.name for c in test._clips] == ["blackswan"]
    assert train.clip(0).shape == (6, 16, 16) and test.clip(0).shape == (5, 16, 16, 3)
    first = cv2.imread(str(root / "JPEGImages" / "480p" / "blackswan" / "00000.jpg"))
    expected = cv2.cvtColor(
        cv2.resize(files._center_crop(first, 1.0), (16, 16), interpolation=cv2.INTER_AREA), cv2.COLOR_BGR2RGB
    )
    np.testing.assert_array_equal(test.clip(0)[0], expected)
    # the 480p folder itself (the Distracting Control Suite's dataset_path) works too
    assert len(VideoPool.create("train", (16, 16), False, video_dir=root / "JPEGImages" / "480p", progress=False)) == 2
    assert len(files.DAVIS17_TRAIN) == 60 and len(files.DAVIS17_VALIDATION) == 30
    assert not set(files.DAVIS17_TRAIN) & set(files.DAVIS17_VALIDATION)


def test_davis_sequences_are_chosen_by_name_and_a_wrong_name_is_refused(tmp_path: Path) -> None:
    root = davis_folder(tmp_path / "DAVIS", {"bear": 3, "boat": 3, "blackswan": 3})
    chosen = VideoPool.create("train", (16, 16), False, video_dir=root, classes=["boat"], progress=False)
    assert [c.path.name for c in chosen._clips] == ["boat"]
    with pytest.raises(VideoSourceError, match=r"blackswan.*not DAVIS 2017 train"):
        VideoPool.create("train", (16, 16), False, video_dir=root, classes=["blackswan"], progress=False)
    only_train = davis_folder(tmp_path / "train-only", {"bear": 3})
    with pytest.raises(VideoSourceError, match="no DAVIS 2017 validation sequence"):
        VideoPool.create("test", (16, 16), False, video_dir=only_train, progress=False)


def test_a_changed_davis_frame_is_a_new_clip(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NOISY_CONTROL_CACHE_DIR", str(tmp_path / "cache"))
    root = davis_folder(tmp_path / "DAVIS", {"bear": 3})
    pool = VideoPool.create("train", (16, 16), False, video_dir=root, progress=False)
    key = pool._clips[0].key((16, 16), False)
    cv2.imwrite(str(root / "JPEGImages" / "480p" / "bear" / "00003.jpg"), np.zeros((48, 64, 3), np.uint8))
    assert pool._clips[0].key((16, 16), False) != key


def test_a_noisydmc_env_shows_davis_videos(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("NOISY_CONTROL_CACHE_DIR", str(tmp_path / "cache"))
    root = davis_folder(tmp_path / "DAVIS", {"bear": 4, "blackswan": 4})
    env = gym.make("NoisyDMC/CheetahRun-diverse-v0", video_dir=str(root), render_quality="fast")
    env.reset(seed=0)
    videos = env.unwrapped.noise_setup()["videos"]
    assert videos["clips"] == 1 and videos["source"] == str(root)
