"""The one network stack: blocks configured by norm and activation, shared by every agent."""

from __future__ import annotations

import pytest
import torch
from torch import nn

from agents.dreamerv3.networks import Decoder, encoder, mlp
from agents.kit.networks import ChannelNorm, ConvDecoder, ConvEncoder, block
from agents.kit.networks import mlp as kit_mlp


def _kinds(module: nn.Module) -> list[str]:
    return [type(m).__name__ for m in module.children()]


def test_a_block_is_its_layer_then_norm_then_activation_and_a_normed_layer_has_no_bias() -> None:
    assert _kinds(kit_mlp(5, 2, 8, 2)) == ["Linear", "ELU", "Linear", "ELU", "Linear"]
    normed = kit_mlp(5, None, 8, 1, norm="layer", activation="silu")
    assert _kinds(normed) == ["Linear", "LayerNorm", "SiLU"]
    assert normed[0].bias is None
    conv = block(nn.Conv2d(3, 4, 3, bias=False), "layer", "relu")
    assert [type(m) for m in conv] == [nn.Conv2d, ChannelNorm, nn.ReLU]


@pytest.mark.parametrize(("norm", "activation"), [("batch", "relu"), ("none", "gelu")])
def test_unknown_norms_and_activations_are_refused_by_name(norm: str, activation: str) -> None:
    with pytest.raises(ValueError, match=f"{norm if norm == 'batch' else activation}"):
        block(nn.Linear(2, 2), norm, activation)


def test_channel_norm_normalises_each_pixels_channels() -> None:
    x = torch.randn(2, 6, 3, 3) * 5 + 2
    y = ChannelNorm(6)(x)
    assert torch.allclose(y.mean(1), torch.zeros(2, 3, 3), atol=1e-5)
    assert torch.allclose(y.var(1, unbiased=False), torch.ones(2, 3, 3), atol=1e-3)


@pytest.mark.parametrize("image_size", [32, 64, 96])
def test_dreamerv3_builds_from_the_kit_blocks_down_to_4_px(image_size: int) -> None:
    enc = encoder(image_size, depth=4)
    assert isinstance(enc, ConvEncoder)
    convs = [m for m in enc.convs if isinstance(m, nn.Conv2d)]
    assert all(c.bias is None and c.padding == (1, 1) for c in convs)
    assert sum(isinstance(m, ChannelNorm) for m in enc.convs) == len(convs)
    images = torch.zeros(2, 5, 3, image_size, image_size)
    embedding = enc(images)
    assert embedding.shape == (2, 5, enc.embedding_size)
    side = image_size // 2 ** len(convs)
    assert 4 <= side < 8 and enc.embedding_size == convs[-1].out_channels * side * side
    decoded = Decoder(10, image_size, depth=4)(torch.zeros(2, 5, 10))
    assert decoded.shape == (2, 5, 3, image_size, image_size)
    assert _kinds(mlp(3, 1, 8, 1)) == ["Linear", "LayerNorm", "SiLU", "Linear"]


def test_the_kit_decoder_takes_a_norm_and_an_activation() -> None:
    plain = ConvDecoder(10, 64, (32, 16, 8))
    normed = ConvDecoder(10, 64, (32, 16, 8), norm="layer", activation="silu")
    assert sum(isinstance(m, nn.ReLU) for m in plain.deconvs) == 3
    assert sum(isinstance(m, ChannelNorm) for m in normed.deconvs) == 3
    assert sum(isinstance(m, nn.SiLU) for m in normed.modules()) == 4  # three blocks and after the linear layer
    assert normed(torch.zeros(4, 10)).shape == (4, 3, 64, 64)
