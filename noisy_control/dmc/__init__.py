"""Noisy DeepMind Control: suite tasks rendered at 64x64 with video backgrounds."""
