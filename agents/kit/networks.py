"""Encoder, decoders and MLP heads of every world-model agent: one stack, configured by norm and
activation.

Each hidden layer is ``block(layer, norm, activation)``: the linear or conv layer, then a norm
(``"none"``, or ``"layer"``: LayerNorm over the features, or over the channels of each pixel for a
conv) and an activation (``"relu"``, ``"elu"`` or ``"silu"``). A layer followed by a norm has no
bias (the norm's shift replaces it). Dreamer v1, TIA, Denoised-MDP, IFactor and ours use no norm
(ReLU convs, ELU MLPs); DreamerV3 uses LayerNorm and SiLU everywhere (``agents.dreamerv3.networks``
builds its encoder, decoder and MLPs from these blocks).

Geometry is picked from the image side (32, 64 or 96 px): at 64 px the layers are exactly
Denoised-MDP's/Dreamer's (encoder k4 s2 without padding, decoder k5 k5 k6 k6 stride 2); at 32 and
96 px the encoder pads (32) or adds a linear layer (96), and the decoder starts from a kernel of
side/8 and doubles with k4 s2 p1 layers.
"""

from __future__ import annotations

import math

import torch
from torch import nn
from torch.distributions import Independent, Normal, TanhTransform, TransformedDistribution

SUPPORTED_SIZES = (32, 64, 96)


def check_image_size(size: int) -> None:
    if size not in SUPPORTED_SIZES:
        raise ValueError(f"image side {size} is not supported; use square HxWx3 uint8 images of side {SUPPORTED_SIZES}")


def preprocess(obs: torch.Tensor) -> torch.Tensor:
    """uint8 images (..., H, W, 3) -> float (..., 3, H, W) in [-0.5, 0.5]."""
    return obs.movedim(-1, -3).float() / 255.0 - 0.5


ACTIVATIONS: dict[str, type[nn.Module]] = {"relu": nn.ReLU, "elu": nn.ELU, "silu": nn.SiLU}
NORMS = ("none", "layer")


class ChannelNorm(nn.Module):
    """LayerNorm over the channels of each pixel: (N, C, H, W)."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.norm = nn.LayerNorm(channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.norm(x.permute(0, 2, 3, 1)).permute(0, 3, 1, 2)


def check_norm_activation(norm: str, activation: str) -> None:
    if norm not in NORMS:
        raise ValueError(f"norm {norm!r} is not one of {NORMS}")
    if activation not in ACTIVATIONS:
        raise ValueError(f"activation {activation!r} is not one of {tuple(ACTIVATIONS)}")


def block(layer: nn.Linear | nn.Conv2d | nn.ConvTranspose2d, norm: str, activation: str) -> list[nn.Module]:
    """A hidden layer: ``layer``, its norm (none, or LayerNorm over features or channels) and activation."""
    check_norm_activation(norm, activation)
    size = layer.out_features if isinstance(layer, nn.Linear) else layer.out_channels
    norms: list[nn.Module] = []
    if norm == "layer":
        norms = [nn.LayerNorm(size) if isinstance(layer, nn.Linear) else ChannelNorm(size)]
    return [layer, *norms, ACTIVATIONS[activation]()]


def mlp(
    in_size: int, out_size: int | None, hidden_size: int, layers: int, norm: str = "none", activation: str = "elu"
) -> nn.Sequential:
    """(..., in_size) -> (..., out_size): ``layers`` hidden blocks of width ``hidden_size``, then a
    linear output layer (none when ``out_size`` is None: the last block's features)."""
    modules: list[nn.Module] = []
    size = in_size
    for _ in range(layers):
        modules += block(nn.Linear(size, hidden_size, bias=norm == "none"), norm, activation)
        size = hidden_size
    if out_size is not None:
        modules.append(nn.Linear(size, out_size))
    return nn.Sequential(*modules)


def _flatten_leading(x: torch.Tensor, keep: int) -> tuple[torch.Tensor, tuple[int, ...]]:
    lead = x.shape[: x.dim() - keep]
    return x.reshape(-1, *x.shape[x.dim() - keep :]), tuple(lead)


class ConvEncoder(nn.Module):
    """Images (..., 3, H, W) float -> embeddings (..., embedding_size).

    One conv block per entry of ``channels`` (kernel 4, stride 2; e.g. 32-64-128-256), then a
    linear layer to ``embedding_size`` when the conv stack gives another size or
    ``always_project`` (as Denoised-MDP's encoder, which has the linear layer even at 1024 ->
    1024); ``embedding_size=None`` keeps the flattened conv output (DreamerV3). ``padding``
    defaults to 1 at 32 px and 0 otherwise (Dreamer's 64-px layers).
    """

    def __init__(
        self,
        image_size: int,
        channels: tuple[int, ...],
        embedding_size: int | None,
        always_project: bool = False,
        norm: str = "none",
        activation: str = "relu",
        padding: int | None = None,
    ) -> None:
        super().__init__()
        check_image_size(image_size)
        if padding is None:
            padding = 1 if image_size == 32 else 0
        layers: list[nn.Module] = []
        in_channels, side = 3, image_size
        for index, out_channels in enumerate(channels):
            if side + 2 * padding < 4:  # the kernel would not fit: torch fails only on the first forward
                raise ValueError(
                    f"encoder_channels has {len(channels)} stride-2 conv layers, but a {image_size}-px image "
                    f"is {side} px after {index}: at most {index} layers at this size"
                )
            conv = nn.Conv2d(in_channels, out_channels, 4, 2, padding, bias=norm == "none")
            layers += block(conv, norm, activation)
            in_channels, side = out_channels, (side + 2 * padding - 4) // 2 + 1
        flat = in_channels * side * side
        self.convs = nn.Sequential(*layers, nn.Flatten())
        embedding_size = flat if embedding_size is None else embedding_size
        same = flat == embedding_size and not always_project
        self.project = nn.Identity() if same else nn.Linear(flat, embedding_size)
        self.embedding_size = embedding_size

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        flat, lead = _flatten_leading(images, 3)
        return self.project(self.convs(flat)).reshape(*lead, self.embedding_size)


class PartEncoders(nn.Module):
    """Images (..., 3, H, W) -> one ``ConvEncoder`` embedding per part, concatenated in the order
    of ``names`` (..., len(names) * embedding_size): TIA's encoder per stream. Each encoder is
    the attribute of its part's name, so its parameters are ``<name>.*``."""

    def __init__(self, image_size: int, channels: tuple[int, ...], embedding_size: int, names: tuple[str, ...]) -> None:
        super().__init__()
        self.names = names
        for name in names:
            self.add_module(name, ConvEncoder(image_size, channels, embedding_size))

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        return torch.cat([getattr(self, name)(images) for name in self.names], -1)


class _Refine(nn.Module):
    """A residual stride-1 3x3 conv layer that adds depth without changing resolution."""

    def __init__(self, channels: int, activation: str = "relu") -> None:
        super().__init__()
        self.conv = nn.Conv2d(channels, channels, 3, 1, 1)
        self.activation = ACTIVATIONS[activation]()

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.activation(self.conv(x))


def refinement_stages(depth: int, stages: int = 3) -> list[int]:
    """How many 3x3 layers follow each inner up-sampling stage: ``depth - 4`` spread round-robin
    from the coarsest stage (depth 8 -> [2, 1, 1]), so the extra depth acts at every resolution."""
    extra = depth - 4
    return [extra // stages + (1 if i < extra % stages else 0) for i in range(stages)]


class PointTransposedConv(nn.ConvTranspose2d):
    """A transposed conv whose input is 1x1 (the decoder's first layer), computed as the matmul it is.

    (N, C_in, 1, 1) -> (N, C_out, k, k): out[n, :, i, j] = x[n] @ weight[:, :, i, j] + bias (no
    padding, dilation or groups; the stride plays no part). The same module, parameters and
    state-dict keys as ``nn.ConvTranspose2d``; a CPU's oneDNN runs this shape as a convolution far
    below the rate of the equivalent matmul, forward and backward, and it is one of the decoder's
    largest layers (docs/agents.md, Speed). Other input sizes fall back to the convolution.
    """

    def forward(self, x: torch.Tensor, output_size: list[int] | None = None) -> torch.Tensor:
        plain = self.padding == (0, 0) and self.dilation == (1, 1) and self.groups == 1
        if x.dim() != 4 or x.shape[-2:] != (1, 1) or not plain or output_size is not None:
            return super().forward(x, output_size)
        # One linear map (cin -> cout * k * k, in the output's channel-major order), so autocast
        # treats it as it treats the convolution (one bf16 matmul, bias included).
        taps = self.kernel_size[0] * self.kernel_size[1]
        bias = None if self.bias is None else self.bias.repeat_interleave(taps)
        out = nn.functional.linear(x.flatten(1), self.weight.flatten(1).t(), bias)
        return out.view(x.shape[0], self.out_channels, *self.kernel_size)


class PhaseTransposedConv(nn.ConvTranspose2d):
    """A stride-2 transposed conv computed as one ordinary conv and a pixel shuffle (sub-pixel).

    (N, C_in, H, W) -> (N, C_out, H_out, W_out), the same sums as ``nn.ConvTranspose2d``: output
    pixel (2u + r, 2v + q) gathers the kernel taps of phase (r, q), so the four phases are four
    ordinary convs with M x M sub-kernels (M = ceil(k / 2), flipped, zero taps where 2m + r >= k),
    stacked as 4 * C_out output channels and interleaved by a pixel shuffle; the padding crops
    the result. The same module, parameters and state-dict keys as ``nn.ConvTranspose2d``. A CPU's
    oneDNN runs a deconvolution with few output channels (the decoder's full-resolution RGB or
    RGB + mask layer) far below the rate of the equivalent convolution, forward and backward
    (``benchmarks/run_profile.py``). Other strides, groups or dilations fall back to the deconvolution.
    """

    def forward(self, x: torch.Tensor, output_size: list[int] | None = None) -> torch.Tensor:
        plain = self.stride == (2, 2) and self.dilation == (1, 1) and self.groups == 1
        square = self.kernel_size[0] == self.kernel_size[1] and self.output_padding == (0, 0)
        if x.dim() != 4 or not plain or not square or output_size is not None:
            return super().forward(x, output_size)
        kernel, pad = self.kernel_size[0], self.padding
        taps = (kernel + 1) // 2
        # weight (C_in, C_out, k, k) -> (C_out * 4, C_in, M, M), output channel o * 4 + r * 2 + q.
        weight = nn.functional.pad(self.weight, (0, 2 * taps - kernel, 0, 2 * taps - kernel))
        weight = weight.reshape(self.in_channels, self.out_channels, taps, 2, taps, 2).flip(2, 4)
        weight = weight.permute(1, 3, 5, 0, 2, 4).reshape(4 * self.out_channels, self.in_channels, taps, taps)
        bias = None if self.bias is None else self.bias.repeat_interleave(4)
        phases = nn.functional.conv2d(x, weight, bias, padding=taps - 1)
        n, _, h, w = phases.shape
        # The pixel shuffle as a view and one permuted copy: a few times faster than
        # pixel_shuffle's CPU kernel (channels-last layouts were slower still, copies included).
        pixels = phases.view(n, self.out_channels, 2, 2, h, w).permute(0, 1, 4, 2, 5, 3)
        out = pixels.reshape(n, self.out_channels, 2 * h, 2 * w)
        height = (x.shape[-2] - 1) * 2 + kernel - 2 * pad[0]
        width = (x.shape[-1] - 1) * 2 + kernel - 2 * pad[1]
        return out[..., pad[0] : pad[0] + height, pad[1] : pad[1] + width]


class ConvDecoder(nn.Module):
    """Features (..., feature_size) -> images (..., out_channels, H, W) (mean of a unit Normal).

    A linear layer and its activation (as Denoised-MDP's decoder: without it the linear layer and
    the first transposed conv would collapse into one linear map; ``activation_after_linear=False``
    for TIA's decoders, which have none), then the 4 up-sampling transposed convs,
    each but the last a ``block`` (ReLU and no norm by default).
    ``depth`` counts conv layers: the 4 up-sampling ones plus ``depth - 4`` residual 3x3
    layers spread over the three inner resolutions (``refinement_stages``). ``out_channels`` is
    3 (RGB) or 4 (RGB + a mask logit for the two-decoder composition).
    """

    def __init__(
        self,
        feature_size: int,
        image_size: int,
        channels: tuple[int, ...],
        depth: int = 4,
        out_channels: int = 3,
        embedding_size: int = 1024,
        activation_after_linear: bool = True,
        norm: str = "none",
        activation: str = "relu",
    ) -> None:
        super().__init__()
        check_image_size(image_size)
        check_norm_activation(norm, activation)
        if len(channels) != 3:
            raise ValueError(f"decoder_channels needs 3 entries (got {channels})")
        if depth < 4:
            raise ValueError(f"decoder depth must be >= 4 (the up-sampling layers), got {depth}")
        self.embedding_size = embedding_size
        self.out_channels = out_channels
        self.image_size = image_size
        linear = nn.Linear(feature_size, embedding_size)
        after = [ACTIVATIONS[activation]()] if activation_after_linear else []
        self.linear = nn.Sequential(linear, *after)
        sizes = [embedding_size, *channels, out_channels]
        if image_size == 64:
            specs = [(5, 2, 0), (5, 2, 0), (6, 2, 0), (6, 2, 0)]
        else:
            specs = [(image_size // 8, 1, 0), (4, 2, 1), (4, 2, 1), (4, 2, 1)]
        refinements = refinement_stages(depth)
        layers: list[nn.Module] = []
        for i, (kernel, stride, padding) in enumerate(specs):
            last = i == len(specs) - 1
            # The first one's input is 1x1 (a matmul). An even kernel without padding (the k6 layers
            # at 64 px) splits into four phases with no zero taps and no crop: faster so, forward
            # and backward. An odd one (k5) pads each phase with zeros, and the k4 p1 layers crop:
            # both measured slower as phases (DreamerV3's decoder, all k4 p1, keeps its deconvolutions).
            even = kernel % 2 == 0 and stride == 2 and padding == 0
            kind = PointTransposedConv if i == 0 else PhaseTransposedConv if even else nn.ConvTranspose2d
            deconv = kind(sizes[i], sizes[i + 1], kernel, stride, padding, bias=last or norm == "none")
            if last:
                layers.append(deconv)
            else:
                layers += block(deconv, norm, activation)
                layers += [_Refine(sizes[i + 1], activation) for _ in range(refinements[i])]
        self.deconvs = nn.Sequential(*layers)
        self.depth = depth

    def conv_layers(self) -> int:
        """Conv layers actually built (the depth the config asked for)."""
        return sum(isinstance(m, nn.ConvTranspose2d | nn.Conv2d) for m in self.deconvs.modules())

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        flat, lead = _flatten_leading(features, 1)
        x = self.linear(flat).reshape(-1, self.embedding_size, 1, 1)
        x = self.deconvs(x)
        return x.reshape(*lead, self.out_channels, self.image_size, self.image_size)


class MLP(nn.Module):
    """(..., in_size) -> (..., out_size): ``mlp`` as a module (ELU blocks without norm by default)."""

    def __init__(
        self, in_size: int, out_size: int, hidden_size: int, layers: int, norm: str = "none", activation: str = "elu"
    ) -> None:
        super().__init__()
        self.net = mlp(in_size, out_size, hidden_size, layers, norm, activation)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.net(x)


class ScalarHead(nn.Module):
    """Features (..., F) -> (...,): the mean of a unit-variance Normal (reward or value)."""

    def __init__(self, feature_size: int, hidden_size: int, layers: int) -> None:
        super().__init__()
        self.mlp = MLP(feature_size, 1, hidden_size, layers)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.mlp(features).squeeze(-1)


class Actor(nn.Module):
    """Features (..., F) -> tanh-Normal over actions (..., A) in [-1, 1] (Dreamer v1's actor)."""

    def __init__(
        self, feature_size: int, action_size: int, hidden_size: int, layers: int,
        init_std: float = 5.0, mean_scale: float = 5.0, min_std: float = 1e-4,
    ) -> None:  # fmt: skip
        super().__init__()
        self.mlp = MLP(feature_size, 2 * action_size, hidden_size, layers)
        self.raw_init_std = math.log(math.exp(init_std) - 1.0)
        self.mean_scale = mean_scale
        self.min_std = min_std

    def forward(self, features: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """Pre-tanh mean and std, each (..., A)."""
        mean, raw_std = self.mlp(features).float().chunk(2, -1)
        mean = self.mean_scale * torch.tanh(mean / self.mean_scale)
        std = nn.functional.softplus(raw_std + self.raw_init_std) + self.min_std
        return mean, std

    def distribution(self, features: torch.Tensor) -> TransformedDistribution:
        mean, std = self(features)
        return TransformedDistribution(Independent(Normal(mean, std), 1), TanhTransform(cache_size=1))

    def act(self, features: torch.Tensor, deterministic: bool = False) -> torch.Tensor:
        """An action (..., A): tanh(mean) if deterministic, else a reparameterised sample."""
        mean, std = self(features)
        if deterministic:
            return torch.tanh(mean)
        return torch.tanh(mean + std * torch.randn_like(mean))
