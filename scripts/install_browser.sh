#!/usr/bin/env bash
# Headless Chromium and its WebDriver for the leaderboard page's browser test
# (tests/leaderboard/test_web_page.py), from Debian's packages; selenium comes with the dev extra.
# Needs root (or sudo) and apt; does nothing when both are already installed.
set -euo pipefail
if command -v chromium >/dev/null && command -v chromedriver >/dev/null; then
    exit 0
fi
sudo=""
if [ "$(id -u)" != 0 ]; then sudo="sudo"; fi
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq chromium chromium-driver
