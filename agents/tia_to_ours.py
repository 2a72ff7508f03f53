"""From TIA to ``ours``, one difference at a time: the links of the chain as configs of ``ours``.

Link 0 is ``tia`` itself. Link 1 is ``ours`` configured with every feature TIA has and the paper's
agent lacks (an encoder per part, an action-conditioned noise prior, posteriors that do not see
each other, decoders of equal depth and width, TIA's adversarial reward term and distractor-only
reconstruction, TIA's KL prices); each later link undoes one of them, and the last is ``ours``
exactly (``OursConfig.preset(preset)``). TIA's numbers come from ``TIAConfig.preset(preset)``, so
each preset has its own chain.

What link 1 keeps of ``ours`` (the kit's differences, not TIA's features): ``ours``'s latent and
MLP sizes, its decoder composition (a mask channel per decoder, not TIA's 1x1 conv over six mask
features), its noise-only image from the noise decoder itself (TIA has a third decoder for it) and
its optimiser split (one group; with the adversarial term a second for the noise stream, its RSSM
and its encoder; TIA has a group per stream and one for the decoders). Link 0 against link 1 measures those together.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from agents.ours import OursConfig
from agents.tia import TIAConfig


@dataclass(frozen=True)
class Link:
    """One agent of the chain: ``ours`` with ``overrides`` (the fields that differ from its preset)."""

    name: str
    """Folder and table name of the link."""
    change: str
    """What this link changes against the one before it."""
    overrides: dict[str, Any]
    """OursConfig fields set on top of the preset (empty: ``ours`` itself)."""

    def config(self, preset: str) -> OursConfig:
        return dataclasses.replace(OursConfig.preset(preset), **self.overrides)

    def set_strings(self) -> tuple[tuple[str, str], ...]:
        """The overrides as the harness's ``--set KEY=VALUE`` pairs."""
        return tuple((key, str(value)) for key, value in self.overrides.items())


def tia_features(preset: str) -> dict[str, dict[str, Any]]:
    """Each feature of TIA that ``ours`` lacks, as the OursConfig fields that switch it on, with
    TIA's own numbers of ``preset``; in the order the chain takes them off."""
    tia = TIAConfig.preset(preset)
    return {
        "KL prices": dict(
            kl_scale=tia.kl_scale, kl_noise_weight=tia.distractor_kl_scale, free_nats=tia.free_nats,
            free_nats_noise=tia.free_nats,
        ),
        "adversarial reward term": dict(
            adversarial_reward_weight=tia.adversarial_reward_scale,
            adversarial_reward_iterations=tia.distractor_reward_iterations,
        ),
        "distractor-only reconstruction": dict(noise_reconstruction_weight=tia.distractor_reconstruction_scale),
        "decoders of equal depth and width": dict(symmetric_decoders=True, noise_decoder_width=1.0),
        "encoder per part": dict(encoder_per_part=True),
        "action-conditioned noise prior": dict(noise_prior_action=True),
        "independent posteriors": dict(posterior="independent"),
    }  # fmt: skip


# The order the chain takes TIA's features off: its loss terms first, then the architecture, the
# KL prices last (they set how much either part holds, which every other link depends on).
ORDER = (
    "adversarial reward term", "distractor-only reconstruction", "decoders of equal depth and width",
    "encoder per part", "action-conditioned noise prior", "independent posteriors", "KL prices",
)  # fmt: skip
UNDONE = {
    "adversarial reward term": "no adversarial reward term",
    "distractor-only reconstruction": "no distractor-only reconstruction",
    "decoders of equal depth and width": "asymmetric decoders (ours's depth and width)",
    "encoder per part": "one encoder",
    "action-conditioned noise prior": "action-free noise prior",
    "independent posteriors": "the structured posterior of Eq. 3",
    "KL prices": "ours's KL prices",
}
NAMES = {
    "adversarial reward term": "no-adversarial",
    "distractor-only reconstruction": "no-noise-only-recon",
    "decoders of equal depth and width": "asymmetric-decoders",
    "encoder per part": "one-encoder",
    "action-conditioned noise prior": "action-free-prior",
    "independent posteriors": "structured-posterior",
    "KL prices": "ours",
}


def chain(preset: str) -> list[Link]:
    """Links 1.. of the chain (link 0 is the ``tia`` agent): TIA's features on ``ours``, then one
    off at a time in ``ORDER``; the last link's config is ``OursConfig.preset(preset)``."""
    features = tia_features(preset)
    remaining = list(ORDER)
    links = [Link("tia-on-ours", "ours with every TIA feature", _merge(features, remaining))]
    while remaining:
        feature = remaining.pop(0)
        links.append(Link(NAMES[feature], UNDONE[feature], _merge(features, remaining)))
    return links


def _merge(features: dict[str, dict[str, Any]], names: list[str]) -> dict[str, Any]:
    merged: dict[str, Any] = {}
    for name in names:
        merged.update(features[name])
    return merged
