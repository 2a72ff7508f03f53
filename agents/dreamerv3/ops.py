"""DreamerV3's ingredients as pure functions ("Mastering Diverse Domains through World Models").

Shapes: logits of categorical latents (..., groups, classes); two-hot logits (..., bins);
scalars (...). No state here: the agent keeps the EMA of the return percentiles itself.
"""

from __future__ import annotations

import torch

from agents.kit.losses import balanced_kl

TWOHOT_BINS = 255
"""Bins of the two-hot reward and critic heads."""
TWOHOT_LIMIT = 20.0
"""The bins span [-20, 20] in symlog space (about +-4.9e8 in real units)."""


def symlog(x: torch.Tensor) -> torch.Tensor:
    """sign(x) ln(|x| + 1): compresses large magnitudes, the identity near 0."""
    return torch.sign(x) * torch.log1p(torch.abs(x))


def symexp(x: torch.Tensor) -> torch.Tensor:
    """The inverse of ``symlog``: sign(x) (exp(|x|) - 1)."""
    return torch.sign(x) * torch.expm1(torch.abs(x))


def twohot_bins(device: torch.device | str | None = None) -> torch.Tensor:
    """The bin centres (TWOHOT_BINS,), evenly spaced in symlog space."""
    return torch.linspace(-TWOHOT_LIMIT, TWOHOT_LIMIT, TWOHOT_BINS, device=device)


def twohot_encode(y: torch.Tensor, bins: torch.Tensor) -> torch.Tensor:
    """Targets y (...) already in bin space -> (..., K): weight split between the two nearest bins
    so that sum_k w_k b_k = y (clipped to the bins' range)."""
    y = y.clamp(float(bins[0]), float(bins[-1]))
    above = torch.searchsorted(bins, y.contiguous(), right=True).clamp(1, len(bins) - 1)
    below = above - 1
    low, high = bins[below], bins[above]
    weight_high = (y - low) / (high - low)
    out = torch.zeros(*y.shape, len(bins), device=y.device, dtype=torch.float32)
    out.scatter_(-1, below.unsqueeze(-1), (1 - weight_high).unsqueeze(-1))
    out.scatter_add_(-1, above.unsqueeze(-1), weight_high.unsqueeze(-1))
    return out


def twohot_mean(logits: torch.Tensor, bins: torch.Tensor) -> torch.Tensor:
    """The prediction in real units: symexp of the expected bin under softmax(logits). (..., K) -> (...)."""
    return symexp((torch.softmax(logits.float(), -1) * bins).sum(-1))


def twohot_loss(logits: torch.Tensor, target: torch.Tensor, bins: torch.Tensor) -> torch.Tensor:
    """Cross-entropy of softmax(logits) (..., K) against twohot(symlog(target)) (...): (...)."""
    encoded = twohot_encode(symlog(target.float()), bins)
    return -(encoded * torch.log_softmax(logits.float(), -1)).sum(-1)


def unimix_probs(logits: torch.Tensor, mix: float) -> torch.Tensor:
    """softmax(logits) mixed with ``mix`` of the uniform distribution over the last dim: no class
    ever has probability 0, so KLs and log-probabilities stay finite."""
    probs = torch.softmax(logits.float(), -1)
    return (1 - mix) * probs + mix / logits.shape[-1]


def straight_through_sample(probs: torch.Tensor) -> torch.Tensor:
    """A one-hot sample (..., K) of each categorical whose gradient is that of ``probs``."""
    index = torch.multinomial(probs.reshape(-1, probs.shape[-1]), 1).reshape(*probs.shape[:-1], 1)
    onehot = torch.zeros_like(probs).scatter_(-1, index, 1.0)
    return onehot + probs - probs.detach()


def categorical_kl(posterior: torch.Tensor, prior: torch.Tensor) -> torch.Tensor:
    """KL(q || p) of probabilities (..., groups, classes), summed over groups and classes: (...)."""
    return (posterior * (torch.log(posterior) - torch.log(prior))).sum((-2, -1))


def kl_balance(
    posterior: torch.Tensor, prior: torch.Tensor, dyn_scale: float, rep_scale: float, free_bits: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """DreamerV3's KL balancing: (loss, dyn, rep), each (...).

    dyn = max(free, KL(sg(q) || p)) trains the prior towards the posterior, rep = max(free,
    KL(q || sg(p))) the posterior towards the prior; loss = dyn_scale dyn + rep_scale rep.
    ``posterior``, ``prior``: probabilities (..., groups, classes).
    """
    dyn, rep = (kl.clamp(min=free_bits) for kl in balanced_kl(categorical_kl, posterior, prior))
    return dyn_scale * dyn + rep_scale * rep, dyn, rep


def percentile_range(returns: torch.Tensor, low: float = 0.05, high: float = 0.95) -> torch.Tensor:
    """The (low, high) quantiles (2,) of all returns: the statistic DreamerV3 tracks by EMA."""
    return torch.quantile(returns.detach().float().flatten(), torch.tensor([low, high], device=returns.device))


def normalise_returns(
    returns: torch.Tensor, ema: torch.Tensor, rate: float = 0.01
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """(offset, scale, new ema) from returns and the running percentile EMA (2,).

    new ema = (1 - rate) ema + rate percentiles; offset = its low end; scale = max(1, high - low):
    returns are divided by the spread of typical returns, never scaled up when it is small.
    """
    new = (1 - rate) * ema + rate * percentile_range(returns)
    return new[0], torch.clamp(new[1] - new[0], min=1.0), new
