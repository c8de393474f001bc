"""A CNN run once over a heading's lattice instead of once per patch.

:func:`dense_network` turns a :class:`~quadtrav.train.model.TraversabilityCNN` into a fully
convolutional network that gives, for every window of P x P samples of an image, the logits
the CNN gives that window as a patch (the *a trous* construction): every pooling keeps
stride 1 and dilates what follows by its size instead, and the dense layers become
convolutions (the first one's kernel is the flattened feature map, dilated by the trunk's
total stride). Batchnorm (inference mode) and ReLU act per sample and carry over unchanged;
dropout is the identity at inference.

A patch is its window less the ground under its robot. With zero-sum first-layer kernels
(``zero_sum_first_layer``) and ``valid`` padding that offset cancels in every first-layer
output, so the network applied to the raw lattice heights equals the patch CNN at every
window, up to float rounding: :func:`dense_logits` relies on it and refuses a CNN without
the constraint. The image is processed in tiles of outputs (plus the P - 1 samples of
context each needs), so memory stays bounded whatever the map's size.

A map kept at a stride ``s`` (every s-th window along and across) needs the logits of those
windows only: ``dense_network(net, stride=s)`` gives the first dense layer's convolution
that stride, so the head (for the baseline CNN nearly all of the work: 845 x 128 weights
per window against its trunk's 5 filters) runs at the kept windows alone. The trunk still
runs at every sample the kept windows' features need, which with pools of 2 and a stride
prime to 2 is every sample.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch
from torch import nn

from quadtrav.train.model import TraversabilityCNN, ZeroSumConv2d

TILE = 256
"""Outputs per tile side: the halo of P - 1 samples then costs (1 + 31 / 256)^2 - 1 = 26%
more work at P = 32, and the improved CNN's widest activation is 128 x 287^2 floats (42 MB)."""


DENSE_HEIGHTS = ("base", "mean")
"""Patch heights the dense pass holds for: each patch less one height of its own, which
zero-sum kernels cancel ('standard' heights also divide each patch by its own scale)."""


def supports_dense(net: TraversabilityCNN, heights: str = "base") -> bool:
    """Whether the dense pass equals the patch CNN on patches of ``heights``: zero-sum
    first-layer kernels, valid padding and heights in :data:`DENSE_HEIGHTS` (any other
    checkpoint is mapped patch by patch)."""
    return (bool(net.arch.get("zero_sum_first_layer")) and net.arch["padding"] == "valid"
            and heights in DENSE_HEIGHTS)


def dense_network(net: TraversabilityCNN, stride: int = 1) -> nn.Sequential:
    """The fully convolutional equivalent of ``net`` (see the module docstring): input
    (B, 1, H, W) heights in metres, output (B, 2, H', W') logits, where output (b, a) is
    the logits of the window whose first sample is input (stride b, stride a);
    H' = (H - P) // stride + 1. The network's ``output_stride`` is ``stride``."""
    if stride < 1:
        raise ValueError(f"stride must be at least 1, got {stride}")
    if not supports_dense(net):
        raise ValueError("the dense pass needs zero-sum first-layer kernels and valid padding")
    layers: list[nn.Module] = []
    dilation = 1
    with torch.no_grad():
        for block in net.features:
            for layer in block:
                if isinstance(layer, nn.Conv2d):
                    weight = (layer.effective_weight() if isinstance(layer, ZeroSumConv2d)
                              else layer.weight)
                    if len(layers) == 0:  # the model's input scale, folded into the kernel
                        weight = weight * net.input_scale
                    layers.append(_conv(weight, layer.bias, dilation))
                elif isinstance(layer, nn.MaxPool2d):
                    size = int(_single(layer.kernel_size))
                    layers.append(nn.MaxPool2d(size, stride=1, dilation=dilation))
                    dilation *= size
                elif isinstance(layer, nn.BatchNorm2d | nn.ReLU):
                    layers.append(layer)
                else:
                    raise TypeError(f"no dense equivalent of {type(layer).__name__}")
        channels = net.features[-1][0].out_channels
        height = width = _feature_side(net)
        for layer in net.head:
            if isinstance(layer, nn.Linear):
                if height:  # the first dense layer: the flattened (C, h, w) feature map,
                    # evaluated at the kept windows only
                    weight = layer.weight.reshape(layer.out_features, channels, height, width)
                    height = width = 0
                    layers.append(_conv(weight, layer.bias, dilation, stride))
                else:
                    layers.append(_conv(layer.weight[:, :, None, None], layer.bias, 1))
            elif isinstance(layer, nn.ReLU):
                layers.append(layer)
            elif not isinstance(layer, nn.Flatten | nn.Dropout):
                raise TypeError(f"no dense equivalent of {type(layer).__name__}")
    dense = nn.Sequential(*layers).eval()
    dense.output_stride = stride
    return dense.to(memory_format=torch.channels_last)


def _single(value: int | tuple[int, ...]) -> int:
    return value if isinstance(value, int) else value[0]


def _feature_side(net: TraversabilityCNN) -> int:
    from quadtrav.train.model import feature_shape

    _, height, width = feature_shape(net.arch)
    if height != width:
        raise ValueError(f"square feature maps only, got {height} x {width}")
    return height


def _conv(weight: torch.Tensor, bias: torch.Tensor | None, dilation: int,
          stride: int = 1) -> nn.Conv2d:
    out_channels, in_channels, kh, kw = weight.shape
    conv = nn.Conv2d(in_channels, out_channels, (kh, kw), stride=stride, dilation=dilation,
                     bias=bias is not None)
    conv.weight.copy_(weight)
    if bias is not None:
        conv.bias.copy_(bias)
    return conv


def tiles(rows: int, cols: int, tile: int = TILE) -> Iterator[tuple[slice, slice]]:
    """The (rows, cols) output slices of a rows x cols output in tiles of ``tile``."""
    for r in range(0, rows, tile):
        for c in range(0, cols, tile):
            yield slice(r, min(r + tile, rows)), slice(c, min(c + tile, cols))


def dense_logits(dense: nn.Sequential, heights: np.ndarray, patch_size: int,
                 inside: np.ndarray | None = None, tile: int = TILE) -> np.ndarray:
    """float32 (2, nb, na) logits of the P x P windows of ``heights`` that start at every
    ``dense.output_stride``-th sample (s): nb = (rows - P) // s + 1, na likewise; tile by
    tile of about ``tile`` samples a side, a tile with no output ``inside`` (an (nb, na)
    mask) skipped (left NaN)."""
    stride = getattr(dense, "output_stride", 1)
    nb = (heights.shape[0] - patch_size) // stride + 1
    na = (heights.shape[1] - patch_size) // stride + 1
    out = np.full((2, nb, na), np.nan, np.float32)
    with torch.inference_mode():
        for rows, cols in tiles(nb, na, max(1, tile // stride)):
            if inside is not None and not inside[rows, cols].any():
                continue
            window = heights[rows.start * stride:(rows.stop - 1) * stride + patch_size,
                             cols.start * stride:(cols.stop - 1) * stride + patch_size]
            image = torch.from_numpy(np.ascontiguousarray(window, np.float32))[None, None]
            logits = dense(image.contiguous(memory_format=torch.channels_last))[0]
            out[:, rows, cols] = logits[:, :rows.stop - rows.start,
                                        :cols.stop - cols.start].numpy()
    return out


def dense_probability(dense: nn.Sequential, heights: np.ndarray, patch_size: int,
                      inside: np.ndarray | None = None, tile: int = TILE) -> np.ndarray:
    """float32 (nb, na) P(traversable) of every kept window (NaN in skipped tiles)."""
    logits = torch.from_numpy(dense_logits(dense, heights, patch_size, inside, tile))
    return torch.softmax(logits, dim=0)[1].numpy()
