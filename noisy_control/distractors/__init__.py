"""Distractors: visual noise layers that never touch the task's physics."""

from noisy_control.distractors.background import VideoBackground, blue_screen_mask

__all__ = ["VideoBackground", "blue_screen_mask"]
