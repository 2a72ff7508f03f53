"""Count keywords are bounded, and a value above a bound is told what it would cost."""

from __future__ import annotations

import gymnasium as gym
import pytest

CHEETAH = "NoisyDMC/CheetahRun-diverse-v0"


@pytest.mark.parametrize(
    ("env_id", "kwargs", "cost"),
    [
        (CHEETAH, {"episode_length": 10**8}, "115 GiB at the bound"),
        (CHEETAH, {"action_repeat": 10**4}, "steps the physics that many times"),
        (CHEETAH, {"procedural_videos": 10**7}, "130 MB at the bound"),
        ("NoisySynthetic/Dot-diverse-v0", {"num_distractors": 10**7}, "drawn on every frame"),
    ],
)
def test_a_count_above_its_bound_names_what_it_would_cost(env_id: str, kwargs: dict, cost: str) -> None:
    with pytest.raises(ValueError, match=cost):
        gym.make(env_id, **kwargs)
    name = next(iter(kwargs))
    with pytest.raises(ValueError, match=f"{name} must be an integer") as below:
        gym.make(env_id, **{name: -1})
    assert "(" + cost not in str(below.value)  # the cost is named only above the bound


def test_an_episode_is_whole_decisions() -> None:
    with pytest.raises(ValueError, match=r"episode_length \(100\) must be a multiple of action_repeat \(3\)"):
        gym.make(CHEETAH, episode_length=100, action_repeat=3)
    assert gym.make(CHEETAH, episode_length=99, action_repeat=3).unwrapped.episode_length == 99


@pytest.mark.parametrize("value", [10**400, 10**5000], ids=["401 digits", "5001 digits"])
def test_an_integer_past_a_floats_range_is_a_keyword_error(value: int) -> None:
    """Not an OverflowError naming no keyword, nor an error message of thousands of digits."""
    with pytest.raises(
        ValueError, match=r"dot_speed must be a finite number in \[0.0, 1.0\], got an integer of"
    ) as error:
        gym.make("NoisySynthetic/Dot-diverse-v0", dot_speed=value)
    assert len(str(error.value)) < 200
