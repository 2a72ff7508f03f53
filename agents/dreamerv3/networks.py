"""DreamerV3's networks: the kit's blocks with LayerNorm + SiLU, a categorical RSSM with a
LayerNorm GRU.

The encoder is the kit's ``ConvEncoder`` with DreamerV3's channels (depth, 2 depth, ... down to
``min_resolution``), padding 1 and no projection; the decoder mirrors it from a linear layer to
the coarsest map (DreamerV3's layout, where the kit's decoder starts from a 1x1 map).
Shapes: images (..., 3, H, W) float; features (..., F); the categorical state is kept flat,
(..., groups * classes) one-hot samples, so the kit's ``LatentState`` and ``RSSM.features``
serve it unchanged.
"""

from __future__ import annotations

import torch
from torch import nn

from agents.dreamerv3.ops import straight_through_sample, unimix_probs
from agents.kit import networks
from agents.kit.networks import ConvEncoder, block, check_image_size
from agents.kit.rssm import LatentState, zero_latent

NORM, ACTIVATION = "layer", "silu"


def mlp(in_size: int, out_size: int | None, units: int, layers: int) -> nn.Sequential:
    """The kit's ``mlp`` with LayerNorm + SiLU blocks."""
    return networks.mlp(in_size, out_size, units, layers, NORM, ACTIVATION)


def zero_output(module: nn.Sequential) -> nn.Sequential:
    """Zero the last layer: a two-hot head then starts predicting 0 (DreamerV3's output init)."""
    last = module[-1]
    nn.init.zeros_(last.weight)
    nn.init.zeros_(last.bias)
    return module


def _stages(image_size: int, min_resolution: int) -> int:
    stages, side = 0, image_size
    while side // 2 >= min_resolution:
        side, stages = side // 2, stages + 1
    return stages


def encoder(image_size: int, depth: int, min_resolution: int = 4) -> ConvEncoder:
    """Images (..., 3, H, W) -> (..., E): k4 s2 p1 conv blocks (depth, 2 depth, ...) with
    ChannelNorm + SiLU down to ``min_resolution``, flattened."""
    check_image_size(image_size)
    channels = tuple(depth * 2**i for i in range(_stages(image_size, min_resolution)))
    return ConvEncoder(image_size, channels, None, norm=NORM, activation=ACTIVATION, padding=1)


class Decoder(nn.Module):
    """Features (..., F) -> images (..., 3, H, W): a linear layer to the coarsest map, then k4 s2
    transposed-conv blocks with ChannelNorm + SiLU (the last plain), mirroring the encoder."""

    def __init__(self, feature_size: int, image_size: int, depth: int, min_resolution: int = 4) -> None:
        super().__init__()
        stages = _stages(image_size, min_resolution)
        self.side = image_size // 2**stages
        self.channels = depth * 2 ** (stages - 1)
        self.image_size = image_size
        self.linear = nn.Linear(feature_size, self.channels * self.side * self.side)
        layers: list[nn.Module] = []
        channels = self.channels
        for i in reversed(range(stages)):
            last = i == 0
            out = 3 if last else depth * 2 ** (i - 1)
            deconv = nn.ConvTranspose2d(channels, out, 4, 2, 1, bias=last)
            layers += [deconv] if last else block(deconv, NORM, ACTIVATION)
            channels = out
        self.deconvs = nn.Sequential(*layers)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        lead = features.shape[:-1]
        x = self.linear(features.reshape(-1, features.shape[-1])).reshape(-1, self.channels, self.side, self.side)
        return self.deconvs(x).reshape(*lead, 3, self.image_size, self.image_size)


class LayerNormGRUCell(nn.Module):
    """DreamerV3's GRU: one linear layer for all gates, LayerNorm, update gate biased by -1 (keeps
    the state at first)."""

    def __init__(self, input_size: int, hidden_size: int) -> None:
        super().__init__()
        self.linear = nn.Linear(input_size + hidden_size, 3 * hidden_size, bias=False)
        self.norm = nn.LayerNorm(3 * hidden_size)

    def forward(self, x: torch.Tensor, h: torch.Tensor) -> torch.Tensor:
        reset, candidate, update = self.norm(self.linear(torch.cat([x, h], -1))).chunk(3, -1)
        reset = torch.sigmoid(reset)
        candidate = torch.tanh(reset * candidate)
        update = torch.sigmoid(update - 1)
        return update * candidate + (1 - update) * h


class CategoricalRSSM(nn.Module):
    """h_t = GRU(h_{t-1}, [z_{t-1}, a_{t-1}]), prior p(z_t | h_t), posterior q(z_t | h_t, e_t), with
    z_t ``groups`` one-hot categoricals of ``classes`` classes, unimix and straight-through samples.

    ``prior``/``posterior`` return probabilities (B, groups, classes) (after unimix).
    """

    def __init__(
        self, embedding_size: int, action_size: int, deterministic_size: int, groups: int, classes: int,
        units: int, unimix: float = 0.01,
    ) -> None:  # fmt: skip
        super().__init__()
        self.action_size = action_size
        self.deterministic_size = deterministic_size
        self.groups, self.classes = groups, classes
        self.stochastic_size = groups * classes
        self.unimix = unimix
        self.transition_input = mlp(self.stochastic_size + action_size, None, units, 1)
        self.gru = LayerNormGRUCell(units, deterministic_size)
        self.prior_net = mlp(deterministic_size, self.stochastic_size, units, 1)
        self.posterior_net = mlp(deterministic_size + embedding_size, self.stochastic_size, units, 1)

    @property
    def feature_size(self) -> int:
        return self.deterministic_size + self.stochastic_size

    def initial(self, batch_size: int, device: torch.device | str) -> LatentState:
        return zero_latent(batch_size, self.deterministic_size, self.stochastic_size, device)

    def _probs(self, raw: torch.Tensor) -> torch.Tensor:
        return unimix_probs(raw.float().reshape(*raw.shape[:-1], self.groups, self.classes), self.unimix)

    def transition(self, state: LatentState, action: torch.Tensor | None) -> torch.Tensor:
        hidden = self.transition_input(torch.cat([state.stochastic, action], -1))
        return self.gru(hidden.to(state.belief.dtype), state.belief).float()

    def prior(self, belief: torch.Tensor) -> torch.Tensor:
        return self._probs(self.prior_net(belief))

    def posterior(self, belief: torch.Tensor, embedding: torch.Tensor) -> torch.Tensor:
        return self._probs(self.posterior_net(torch.cat([belief, embedding], -1)))

    def sample(self, probs: torch.Tensor, mode: bool = False) -> torch.Tensor:
        """A flat (B, groups * classes) state: straight-through one-hot samples, or the mode."""
        if mode:
            onehot = torch.zeros_like(probs).scatter_(-1, probs.argmax(-1, keepdim=True), 1.0)
        else:
            onehot = straight_through_sample(probs)
        return onehot.reshape(*probs.shape[:-2], self.stochastic_size)

    def imagine_step(self, state: LatentState, action: torch.Tensor | None) -> LatentState:
        belief = self.transition(state, action)
        return LatentState(belief, self.sample(self.prior(belief)))
