"""The one traversability CNN; the paper's baseline and improved models are configs of it.

A patch (P x P heights in metres, relative to the ground under the robot, heading along +x)
is scaled by ``input_scale`` and passes through conv blocks (conv 3x3 -> [batchnorm] ->
ReLU -> [max-pool]), then a hidden dense layer (ReLU, [dropout]) and a 2-way output. The
network returns logits (class 1 = traversable); :func:`traversable_probability` applies
the softmax. ``features`` (the conv trunk) and ``head`` (the dense layers) are separate
modules, so the trunk can run over a whole map at once.

With ``zero_sum_first_layer``, each first-layer kernel has its mean subtracted in the
forward pass (:class:`ZeroSumConv2d`): with ``valid`` padding every first-layer output is a
full dot product with a kernel that sums to zero, so a constant added to the whole patch
cancels exactly and the network sees height differences only. The ground height each patch
subtracts then changes nothing past the first layer, which is what lets neighbouring poses
share one pass over a map (:mod:`quadtrav.maps.dense`).

With 32 x 32 patches, ``valid`` padding and 2 x 2 pooling:

- baseline (5-5-5, pool after the last block): 32 -> 30 -> 28 -> 26 -> pool 13, so
  13 * 13 * 5 = 845 features -> dense 128 -> 2; 109,056 parameters;
- improved (32-64-128, batchnorm, pool after each block): 32 -> 30 -> 15 -> 13 -> 6 -> 4 ->
  2, so 2 * 2 * 128 = 512 features -> dense 128 -> dropout -> 2; 158,818 parameters.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch
from torch import nn


def feature_shape(arch: Mapping[str, Any]) -> tuple[int, int, int]:
    """(channels, height, width) of the conv trunk's output for one patch."""
    size = int(arch["patch_size"])
    filters = list(arch["filters"])
    for i in range(len(filters)):
        if arch["padding"] == "valid":
            size -= int(arch["kernel_size"]) - 1
        if _pools_after(arch["pool"], i, len(filters)):
            size //= int(arch["pool_size"])
    return filters[-1], size, size


def _pools_after(pool: str, block: int, blocks: int) -> bool:
    return pool == "each" or (pool == "last" and block == blocks - 1)


class ZeroSumConv2d(nn.Conv2d):
    """A convolution whose every kernel (over its input channels and taps) sums to zero:
    the stored weight's mean is subtracted in each forward pass, so the optimizer trains
    the stored weight freely and the constraint holds exactly, by construction."""

    def effective_weight(self) -> torch.Tensor:
        """The kernels the convolution applies: the stored ones less their means."""
        return self.weight - self.weight.mean(dim=(1, 2, 3), keepdim=True)

    def forward(self, inputs: torch.Tensor) -> torch.Tensor:
        return self._conv_forward(inputs, self.effective_weight(), self.bias)


class TraversabilityCNN(nn.Module):
    """Conv blocks, a hidden dense layer and a 2-way output (logits)."""

    def __init__(self, *, patch_size: int, input_scale: float, filters: list[int],
                 kernel_size: int, padding: str, batchnorm: bool, pool: str, pool_size: int,
                 dense: int, dropout: float, zero_sum_first_layer: bool = False):
        super().__init__()
        if zero_sum_first_layer and padding != "valid":
            raise ValueError("zero_sum_first_layer needs valid padding: a zero-padded border "
                             "breaks the cancellation of a constant offset")
        self.arch = {
            "patch_size": int(patch_size), "input_scale": float(input_scale),
            "filters": [int(f) for f in filters], "kernel_size": int(kernel_size),
            "padding": padding, "batchnorm": bool(batchnorm), "pool": pool,
            "pool_size": int(pool_size), "dense": int(dense), "dropout": float(dropout),
            "zero_sum_first_layer": bool(zero_sum_first_layer),
        }
        self.input_scale = float(input_scale)
        blocks: list[nn.Module] = []
        in_channels = 1
        for i, out_channels in enumerate(filters):
            conv = ZeroSumConv2d if zero_sum_first_layer and i == 0 else nn.Conv2d
            layers: list[nn.Module] = [conv(
                in_channels, out_channels, kernel_size,
                padding=0 if padding == "valid" else kernel_size // 2,
                bias=not batchnorm,  # batchnorm's shift makes a conv bias redundant
            )]
            if batchnorm:
                layers.append(nn.BatchNorm2d(out_channels))
            layers.append(nn.ReLU())
            if _pools_after(pool, i, len(filters)):
                layers.append(nn.MaxPool2d(pool_size))
            blocks.append(nn.Sequential(*layers))
            in_channels = out_channels
        self.features = nn.Sequential(*blocks)
        channels, height, width = feature_shape(self.arch)
        head: list[nn.Module] = [nn.Flatten(), nn.Linear(channels * height * width, dense),
                                 nn.ReLU()]
        if dropout > 0:
            head.append(nn.Dropout(dropout))
        head.append(nn.Linear(dense, 2))
        self.head = nn.Sequential(*head)
        # Channels-last conv weights make every conv and pool run in NHWC on the CPU: the
        # same function (float sums reordered), measured here (2 threads, batches of 256):
        # training +18% samples/s (improved) and +53% (baseline), inference +41% and +89%
        # (benchmarks/bench_train.py and bench_traversability_map.py measure it each run).
        self.to(memory_format=torch.channels_last)

    def forward(self, patches: torch.Tensor) -> torch.Tensor:
        """Logits (B, 2) for patches (B, 1, P, P) or (B, P, P)."""
        if patches.ndim == 3:
            patches = patches.unsqueeze(1)
        return self.head(self.features(patches * self.input_scale))


def build_cnn(arch: Mapping[str, Any]) -> TraversabilityCNN:
    """The CNN of an architecture mapping (``ModelConfig.architecture()``)."""
    return TraversabilityCNN(**arch)


def parameter_count(model: nn.Module) -> int:
    """Trainable parameters (batchnorm's running statistics are buffers, not counted)."""
    return sum(p.numel() for p in model.parameters() if p.requires_grad)


def traversable_probability(logits: torch.Tensor) -> torch.Tensor:
    """P(traversable) for each row of 2-way logits: the softmax output's class 1."""
    return torch.softmax(logits, dim=-1)[..., 1]
