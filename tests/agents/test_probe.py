"""The probe's two regressors on data whose answer is known by construction."""

from __future__ import annotations

import numpy as np
import pytest

from agents.probe import probe_r2


def _data(n: int = 1200, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    x = rng.uniform(-1, 1, (n, 3))
    y = np.stack([2 * x[:, 0] + 0.5, x[:, 1] ** 2, np.full(n, 3.0)], 1)  # linear, even, constant
    return x, y


def test_linear_target_is_found_by_both_and_an_even_one_only_by_the_mlp() -> None:
    x, y = _data()
    train, test = slice(0, 900), slice(900, None)
    mean, per_dim = probe_r2(x[train], y[train], x[test], y[test], kind="linear")
    assert per_dim[0] > 0.99 and abs(per_dim[1]) < 0.05 and per_dim[2] is None  # x^2 has no linear part
    assert np.isclose(mean, np.mean(per_dim[:2]))
    _, mlp = probe_r2(x[train], y[train], x[test], y[test], kind="mlp")
    assert mlp[0] > 0.95 and mlp[1] > 0.8


def test_features_without_the_target_score_near_zero() -> None:
    x, y = _data()
    noise = np.random.default_rng(1).normal(size=x.shape)
    for kind in ("linear", "mlp"):
        mean, _ = probe_r2(noise[:900], y[:900], noise[900:], y[900:], kind=kind)
        assert mean < 0.05, (kind, mean)


def _debug_agent(name: str, env):
    from agents.zoo import agent_class

    cls = agent_class(name)
    return cls.build(env, cls.config_preset("debug"))


DMC_KWARGS = {"render_quality": "fast", "procedural_videos": 2, "episode_length": 16}


def test_reconstruction_numbers_of_a_two_image_model_on_noisydmc() -> None:
    import gymnasium as gym

    from agents import probe

    env = gym.make("NoisyDMC/CheetahRun-diverse-v0", split="test", **DMC_KWARGS)
    numbers = probe.reconstruction_numbers(_debug_agent("ours", env), env, episodes=2)
    assert set(numbers) == {
        "recon_mse_observation", "recon_mask_iou", "recon_mse_agent_from_state_image",
        "recon_mse_agent_from_noise_image", "recon_mse_video_from_state_image", "recon_mse_video_from_noise_image",
        "recon_foreground_share", "recon_foreground_share_at_reset", "recon_actions_at_one_bound", "recon_mask_mean",
        "recon_mse_agent_from_mean_render", "recon_mse_video_from_mean_frame",
    }  # fmt: skip
    assert all(0.0 <= value <= 1.0 for value in numbers.values())
    one_image = probe.reconstruction_numbers(_debug_agent("dreamer", env), env, episodes=1)
    assert set(one_image) == {
        "recon_mse_observation", "recon_foreground_share", "recon_foreground_share_at_reset",
        "recon_actions_at_one_bound", "recon_mse_agent_from_mean_render", "recon_mse_video_from_mean_frame",
    }  # fmt: skip
    dot = gym.make("NoisySynthetic/Dot-diverse-v0")
    assert probe.reconstruction_numbers(_debug_agent("ours", dot), dot) == {}  # no true layers there


def test_reconstruction_numbers_score_decoders_that_draw_the_truth(monkeypatch: pytest.MonkeyPatch) -> None:
    """Decoders drawing exactly the true layers score 0 error and IoU 1; swapped, they score the
    error of the other layer and the complement's IoU: the numbers tell the two apart."""
    import gymnasium as gym

    from agents import probe

    env = gym.make("NoisyDMC/CheetahRun-diverse-v0", split="test", **DMC_KWARGS)
    agent = _debug_agent("ours", env)
    collect = probe.collect_episodes

    def truth(swapped: bool):
        def decoded(agent, data, episode=0):
            render = data["layer_render"][episode]
            video = np.repeat(data["layer_video_frame"][episode][..., None], 3, -1)
            agent_mask = np.repeat((~data["layer_background_mask"][episode])[..., None], 3, -1)
            state, noise = (video, render) if swapped else (render, video)
            mask = (~agent_mask if swapped else agent_mask).astype(np.uint8) * 255
            return {"observation": data["obs"][episode], "reconstruction": data["obs"][episode],
                    "state": state, "noise": noise, "mask": mask}  # fmt: skip

        return decoded

    monkeypatch.setattr(probe, "collect_episodes", collect)
    monkeypatch.setattr(probe, "decoded_images", truth(False))
    right = probe.reconstruction_numbers(agent, env, episodes=1)
    assert right["recon_mse_observation"] == 0.0 and right["recon_mask_iou"] == 1.0
    assert right["recon_mse_agent_from_state_image"] == 0.0 and right["recon_mse_video_from_noise_image"] == 0.0
    monkeypatch.setattr(probe, "decoded_images", truth(True))
    wrong = probe.reconstruction_numbers(agent, env, episodes=1)
    assert wrong["recon_mse_agent_from_noise_image"] == 0.0 and wrong["recon_mse_video_from_state_image"] == 0.0
    assert wrong["recon_mse_agent_from_state_image"] > 0.01 and wrong["recon_mask_iou"] == 0.0


def test_foreground_share_and_actions_at_bound_count_the_right_axes(monkeypatch: pytest.MonkeyPatch) -> None:
    """Episodes whose agent is in view only on the first frame: share 1/T over all frames, 1 at
    reset (the two axes of the layers are not mixed up); of six action components after t = 0,
    one at one bound throughout and one flipping between the bounds: (1 + about 1/2) / 6."""
    import gymnasium as gym

    from agents import probe

    env = gym.make("NoisyDMC/CheetahRun-diverse-v0", split="test", **DMC_KWARGS)
    collect = probe.collect_episodes
    lengths = []

    def out_of_view_after_reset(*args, **kwargs):
        data = collect(*args, **kwargs)
        data["layer_background_mask"][:] = True
        data["layer_background_mask"][:, 0] = False
        lengths.append(data["layer_background_mask"].shape[1])
        data["action"][:, 1:] = 0.5
        data["action"][:, 1:, 0] = -0.995  # the first of cheetah's 6 components pushes constantly
        data["action"][:, 1:, 1] = np.where(np.arange(lengths[-1] - 1) % 2, 1.0, -1.0)  # the second flips
        return data

    monkeypatch.setattr(probe, "collect_episodes", out_of_view_after_reset)
    numbers = probe.reconstruction_numbers(_debug_agent("ours", env), env, episodes=2)
    assert lengths[0] > 2
    assert numbers["recon_foreground_share_at_reset"] == 1.0
    assert numbers["recon_foreground_share"] == pytest.approx(1 / lengths[0])
    # component 0 all the time at one bound, component 1 half the time at each (t = 0 left out)
    flips = lengths[0] - 1
    assert numbers["recon_actions_at_one_bound"] == pytest.approx((1 + (flips + 1) // 2 / flips) / 6)


def test_the_mean_image_baselines_are_the_errors_of_a_fixed_template(monkeypatch: pytest.MonkeyPatch) -> None:
    """Renders all 255 on odd frames and all 0 on even ones (the agent everywhere): their mean is
    255 p with p the share of odd frames, so the template's error is p (1 - p) (1/4 for an even
    count); a video frame that never changes is its own mean (error 0)."""
    import gymnasium as gym

    from agents import probe

    env = gym.make("NoisyDMC/CheetahRun-diverse-v0", split="test", **DMC_KWARGS)
    collect = probe.collect_episodes
    lengths = []

    def blinking(*args, **kwargs):
        data = collect(*args, **kwargs)
        steps = data["layer_render"].shape[1]
        lengths.append(steps)
        data["layer_render"][:] = np.where(np.arange(steps) % 2, 255, 0).astype(np.uint8)[None, :, None, None, None]
        data["layer_background_mask"][:] = False
        data["layer_background_mask"][:, :, 0, 0] = True  # one background pixel for the video's number
        data["layer_video_frame"][:] = 90
        return data

    monkeypatch.setattr(probe, "collect_episodes", blinking)
    numbers = probe.reconstruction_numbers(_debug_agent("ours", env), env, episodes=2)
    odd = (lengths[0] // 2) / lengths[0]
    assert lengths[0] > 2
    assert numbers["recon_mse_agent_from_mean_render"] == pytest.approx(odd * (1 - odd))
    assert numbers["recon_mse_video_from_mean_frame"] == 0.0


def test_pooled_pixels_are_block_means_in_unit_range() -> None:
    from agents.pixel_probe import pooled_pixels

    frame = np.zeros((4, 4, 3), np.uint8)
    frame[:2, :2, 0] = 255  # the top-left block, red only
    frame[2:, 2:, 2] = [[51, 102], [153, 204]]  # the bottom-right block, blue: mean 127.5
    pooled = pooled_pixels(frame[None], pool=2)
    assert pooled.shape == (1, 12) and pooled.dtype == np.float32
    blocks = pooled.reshape(2, 2, 3)
    assert blocks[0, 0, 0] == 1.0 and blocks[1, 1, 2] == 0.5 and blocks.sum() == 1.5


def test_the_pixel_reference_reads_the_dot_from_its_frame() -> None:
    """On the synthetic env the dot and the target are drawn where the state says: one frame's
    pooled pixels hold them (linear R2 measured 0.91 on these 6 episodes)."""
    import gymnasium as gym

    import noisy_control  # noqa: F401  (registers the IDs)
    from agents.pixel_probe import probe_pixels

    env = gym.make("NoisySynthetic/Dot-diverse-v0", split="test")
    reference = probe_pixels(env, episodes=6)
    assert reference["r2_state_from_pixels"] > 0.85
    assert {"mlp_r2_state_from_pixels", "r2_noise_from_pixels", "mlp_r2_noise_from_pixels"} <= set(reference)
    assert (reference["episodes"], reference["fit_episodes"], reference["pixel_features"]) == (6.0, 4.0, 192.0)


def test_the_first_episodes_of_a_longer_pixel_collection_are_those_of_a_shorter_one() -> None:
    """The probe-episodes benchmark fits on prefixes of one collection: each prefix must be the
    collection of that many episodes."""
    import gymnasium as gym

    import noisy_control  # noqa: F401  (registers the IDs)
    from agents.pixel_probe import collect_pixel_episodes

    env = gym.make("NoisySynthetic/Dot-diverse-v0", split="test", episode_length=40)
    short, long = collect_pixel_episodes(env, 2), collect_pixel_episodes(env, 3)
    assert all(np.array_equal(short[key], long[key][:2]) for key in short) and len(long["pixels"]) == 3
