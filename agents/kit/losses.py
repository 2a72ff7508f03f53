"""Losses of the world-model agents as plain functions (no state, no modules)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import torch

from agents.kit.rssm import Gaussian


def gaussian_kl(posterior: Gaussian, prior: Gaussian) -> torch.Tensor:
    """KL(q || p) of diagonal Gaussians, summed over the last dim: (..., S) -> (...)."""
    var_ratio = (posterior.std / prior.std) ** 2
    mean_term = ((posterior.mean - prior.mean) / prior.std) ** 2
    return 0.5 * (var_ratio + mean_term - 1.0 - torch.log(var_ratio)).sum(-1)


def free_nats_kl(kl: torch.Tensor, free_nats: float, after_mean: bool = False) -> torch.Tensor:
    """Mean of KL (T, B) clamped below at ``free_nats``: per time step and batch element
    (Denoised-MDP, IFactor; no clamp at 0 free nats), or the mean itself (``after_mean``: TIA's
    ``max(mean KL, free_nats)``)."""
    if after_mean:
        return kl.mean().clamp(min=free_nats)
    if free_nats > 0:
        kl = kl.clamp(min=free_nats)
    return kl.mean()


D = TypeVar("D")


def balanced_kl(
    kl: Callable[[D, D], torch.Tensor], posterior: D, prior: D, detach: Callable[[D], D] = lambda d: d.detach()
) -> tuple[torch.Tensor, torch.Tensor]:
    """KL balancing (DreamerV2, DreamerV3): (KL(sg(q) || p), KL(q || sg(p))), each (...).

    The first trains the prior towards the posterior, the second the posterior towards the prior;
    the agent weighs them (IFactor: balance and 1 - balance; DreamerV3: its dyn and rep scales).
    ``kl`` is the divergence of the distributions' kind (``gaussian_kl``, a categorical one).
    """
    return kl(detach(posterior), prior), kl(posterior, detach(prior))


class Losses(dict):
    """``total_losses``'s optimiser losses by name, carrying the terms they were summed from, so
    ``gradient_classes`` can say which losses count each term how many times."""

    def __init__(self, terms: dict[str, Any], derived: dict[str, tuple[str, ...]]) -> None:
        super().__init__()
        self.terms, self.derived = terms, derived

    def counts(self, name: str, term: Any) -> int:
        """How many times loss ``name`` adds ``term`` (a derived loss: through its parts too)."""
        own = int(name in term.losses)
        if name not in self.derived:
            return own
        return own + sum(self.counts(part, term) for part in self.derived[name])

    def gradient_classes(self, names: tuple[str, ...]) -> list[tuple[torch.Tensor, dict[str, int]]]:
        """The terms grouped by how many times each of the losses ``names`` counts them:
        [(the sum of ``scale * value`` of the class's terms, {loss: count})], counts all > 0.

        The gradient of loss ``n`` is the sum over classes of count * the class sum's gradient,
        so one backward pass per class gives every optimiser its gradient: a term that several
        losses share (a reconstruction through the decoders) is differentiated once, not once
        per loss. A term no loss of ``names`` counts is left out."""
        classes: dict[tuple[int, ...], torch.Tensor] = {}
        for term in self.terms.values():
            key = tuple(self.counts(name, term) for name in names)
            if any(key):
                value = term.value if term.scale == 1.0 else term.scale * term.value
                classes[key] = value if key not in classes else classes[key] + value
        return [(value, {n: c for n, c in zip(names, key, strict=True) if c}) for key, value in classes.items()]


def total_losses(terms: dict[str, Any], derived: dict[str, tuple[str, ...]]) -> Losses:
    """Each optimiser loss as the sum, in the terms' order, of ``scale * value`` of the terms
    (``LossTerm``) that name it; a loss in ``derived`` starts as the sum of the losses it names
    and then adds its own terms. Scale 1 adds the value itself."""
    losses = Losses(terms, derived)

    def add(name: str, value: torch.Tensor) -> None:
        losses[name] = value if name not in losses else losses[name] + value

    for term in terms.values():
        for name in term.losses:
            if name not in derived:
                add(name, term.value if term.scale == 1.0 else term.scale * term.value)
    for name, parts in derived.items():
        total = losses[parts[0]]
        for part in parts[1:]:
            total = total + losses[part]
        for term in terms.values():
            if name in term.losses:
                total = total + (term.value if term.scale == 1.0 else term.scale * term.value)
        losses[name] = total
    return losses


def image_nll(prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Negative log-likelihood (up to a constant) of a unit-std Normal over images.

    prediction, target: (T, B, 3, H, W); summed over pixels and channels, mean over T and B.
    """
    # One fused kernel forward and backward (the sum of squares over T x B frames, then the mean
    # over them), where the written-out difference, square, sum and mean are four passes each way.
    frames = prediction.shape[:-3].numel()
    return 0.5 * torch.nn.functional.mse_loss(prediction.float(), target, reduction="sum") / frames


def scalar_nll(prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Unit-std Normal NLL (up to a constant) of scalars (T, B), mean over all."""
    return 0.5 * (prediction.float() - target).pow(2).mean()


def cross_correlation(a: torch.Tensor, b: torch.Tensor, eps: float = 1e-5) -> torch.Tensor:
    """Mean squared correlation coefficient between every dim of ``a`` and every dim of ``b``.

    a: (..., Da), b: (..., Db), leading dims flattened into samples; each dim is standardised over
    the samples, so the result is in [0, 1]: 0 for uncorrelated parts, 1 for copies.
    """
    a = a.reshape(-1, a.shape[-1]).float()
    b = b.reshape(-1, b.shape[-1]).float()
    a = (a - a.mean(0)) / (a.std(0) + eps)
    b = (b - b.mean(0)) / (b.std(0) + eps)
    correlation = a.T @ b / (a.shape[0] - 1)
    return correlation.pow(2).mean()


def compose_images(
    state_out: torch.Tensor, noise_out: torch.Tensor, mode: str
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Compose the observation from the two decoders.

    state_out, noise_out: (..., 4, H, W) for 'mask' (RGB + a mask logit) or (..., 3, H, W) for
    'additive'. Returns (observation, state image, noise image, mask), the mask (..., 1, H, W)
    being the weight of the state image (all 1 for 'additive', shown for the grid only).
    'mask' follows TIA: m = sigmoid(l_s - l_z) (a softmax over the two logits),
    o = m * o_s + (1 - m) * o_z. 'additive': o = o_s + o_z.
    """
    if mode == "mask":
        # split, not indexing: its backward concatenates the two gradients, where each index's
        # backward would fill a zero tensor of the whole output and copy its part in.
        state_img, state_logit = state_out.split((3, 1), dim=-3)
        noise_img, noise_logit = noise_out.split((3, 1), dim=-3)
        mask = torch.sigmoid(state_logit.float() - noise_logit.float())
        # lerp: noise + m * (state - noise), one kernel for m * o_s + (1 - m) * o_z; in float32,
        # the mask's dtype, as the written-out sum was under bf16 autocast (lerp does not promote).
        return torch.lerp(noise_img.float(), state_img.float(), mask), state_img, noise_img, mask
    if mode == "additive":
        mask = torch.ones_like(state_out[..., :1, :, :])
        return state_out + noise_out, state_out, noise_out, mask
    raise ValueError(f"unknown composition {mode!r}; use 'mask' or 'additive'")


def lambda_returns(
    rewards: torch.Tensor, values: torch.Tensor, discount: float | torch.Tensor, lambda_: float
) -> torch.Tensor:
    """TD(lambda) returns of an imagined trajectory.

    rewards: (H, N) rewards r_1..r_H of the imagined states 1..H; values: (H + 1, N) values
    v_0..v_H; discount: a number or (H, N), the discount d_k of the step into state k + 1 (gamma
    times a continuation probability). Returns (H, N):
    R_k = r_{k+1} + d_k * ((1 - lambda) v_{k+1} + lambda R_{k+1}), bootstrapped with R_H = v_H.
    """
    horizon = rewards.shape[0]
    returns = []
    last = values[-1]
    for k in reversed(range(horizon)):
        d = discount[k] if isinstance(discount, torch.Tensor) else discount
        last = rewards[k] + d * ((1 - lambda_) * values[k + 1] + lambda_ * last)
        returns.append(last)
    return torch.stack(returns[::-1])


def detached_metrics(metrics: dict[str, torch.Tensor | float]) -> dict[str, torch.Tensor]:
    """Scalar metrics kept on their device, cut from the graph: reading them is left to whoever
    needs them (``WorldModelAgent.metrics``), so an update never waits for the device."""
    return {
        k: (v.detach().float() if isinstance(v, torch.Tensor) else torch.tensor(float(v))) for k, v in metrics.items()
    }
