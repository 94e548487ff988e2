"""The two-frame 3D-box RetinaNet (seed App. 5) in plain torch.

A ResNet (depth 18, 34 or 50; ``width`` scales every stage's channels) whose first
convolution takes 6 channels -- the frame and a rolling-average frame, both BGR in [0, 1] --
an FPN over strides 8, 16 and 32 (P3-P5) plus P6 and P7, and two heads shared across levels:
classification [n, A * C] (class = argmax, confidence = max of the sigmoid, eq. 27-28) and
regression [n, A * 8] (eq. 29-30, :mod:`i24_detect.box_coder`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from torch import nn

from i24_msgs_py.errors import I24Error

__all__ = ["DetectorConfig", "RetinaNet3D"]

_BLOCKS = {18: ("basic", (2, 2, 2, 2)), 34: ("basic", (3, 4, 6, 3)),
           50: ("bottleneck", (3, 4, 6, 3))}


@dataclass(frozen=True)
class DetectorConfig:
    """Architecture.  depth: 18 / 34 / 50.  width: channel multiplier of the ResNet (1.0 =
    the standard 64-128-256-512).  fpn_channels, head_convs: FPN width and convolutions per
    head.  num_classes: vehicle classes.  anchor_sizes: base anchor size (px at the network's
    input) per level P3..P7; ratios (h / w) and scales as in RetinaNet."""

    depth: int = 18
    width: float = 1.0
    fpn_channels: int = 256
    head_convs: int = 4
    num_classes: int = 8
    anchor_sizes: tuple[float, ...] = (32.0, 64.0, 128.0, 256.0, 512.0)
    ratios: tuple[float, ...] = (0.5, 1.0, 2.0)
    scales: tuple[float, ...] = (1.0, 2 ** (1 / 3), 2 ** (2 / 3))

    def __post_init__(self) -> None:
        if self.depth not in _BLOCKS:
            raise I24Error(f"detector depth: must be one of 18, 34, 50, got {self.depth}")
        if not 0 < self.width <= 2 or self.fpn_channels < 8 or self.head_convs < 1:
            raise I24Error("detector: need 0 < width <= 2, fpn_channels >= 8, head_convs >= 1")
        if len(self.anchor_sizes) != 5:
            raise I24Error("detector anchor_sizes: one per level P3..P7 (5)")

    @property
    def num_anchors(self) -> int:
        return len(self.ratios) * len(self.scales)


class _Basic(nn.Module):
    expansion = 1

    def __init__(self, cin: int, c: int, stride: int) -> None:
        super().__init__()
        self.conv1 = nn.Conv2d(cin, c, 3, stride, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(c)
        self.conv2 = nn.Conv2d(c, c, 3, 1, 1, bias=False)
        self.bn2 = nn.BatchNorm2d(c)
        self.down = (nn.Sequential(nn.Conv2d(cin, c, 1, stride, bias=False), nn.BatchNorm2d(c))
                     if stride != 1 or cin != c else nn.Identity())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = torch.relu(self.bn1(self.conv1(x)))
        return torch.relu(self.bn2(self.conv2(y)) + self.down(x))


class _Bottleneck(nn.Module):
    expansion = 4

    def __init__(self, cin: int, c: int, stride: int) -> None:
        super().__init__()
        out = c * 4
        self.body = nn.Sequential(
            nn.Conv2d(cin, c, 1, bias=False), nn.BatchNorm2d(c), nn.ReLU(inplace=True),
            nn.Conv2d(c, c, 3, stride, 1, bias=False), nn.BatchNorm2d(c), nn.ReLU(inplace=True),
            nn.Conv2d(c, out, 1, bias=False), nn.BatchNorm2d(out))
        self.down = (nn.Sequential(nn.Conv2d(cin, out, 1, stride, bias=False),
                                   nn.BatchNorm2d(out))
                     if stride != 1 or cin != out else nn.Identity())

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.relu(self.body(x) + self.down(x))


class _ResNet(nn.Module):
    """Stem (6 input channels) and four stages; returns C3, C4, C5."""

    def __init__(self, depth: int, width: float) -> None:
        super().__init__()
        kind, counts = _BLOCKS[depth]
        block = _Basic if kind == "basic" else _Bottleneck
        base = [max(8, int(round(c * width))) for c in (64, 128, 256, 512)]
        self.stem = nn.Sequential(nn.Conv2d(6, base[0], 7, 2, 3, bias=False),
                                  nn.BatchNorm2d(base[0]), nn.ReLU(inplace=True),
                                  nn.MaxPool2d(3, 2, 1))
        cin, stages = base[0], []
        for i, (c, n) in enumerate(zip(base, counts, strict=True)):
            layers = []
            for j in range(n):
                layers.append(block(cin, c, 2 if (j == 0 and i > 0) else 1))
                cin = c * block.expansion
            stages.append(nn.Sequential(*layers))
        self.stages = nn.ModuleList(stages)
        self.out_channels = [c * block.expansion for c in base[1:]]

    def forward(self, x: torch.Tensor) -> list[torch.Tensor]:
        x = self.stem(x)
        feats = []
        for stage in self.stages:
            x = stage(x)
            feats.append(x)
        return feats[1:]


class _FPN(nn.Module):
    def __init__(self, in_channels: list[int], c: int) -> None:
        super().__init__()
        self.lateral = nn.ModuleList(nn.Conv2d(ci, c, 1) for ci in in_channels)
        self.smooth = nn.ModuleList(nn.Conv2d(c, c, 3, 1, 1) for _ in in_channels)
        self.p6 = nn.Conv2d(in_channels[-1], c, 3, 2, 1)
        self.p7 = nn.Conv2d(c, c, 3, 2, 1)

    def forward(self, feats: list[torch.Tensor]) -> list[torch.Tensor]:
        lat = [f(x) for f, x in zip(self.lateral, feats, strict=True)]
        for i in range(len(lat) - 2, -1, -1):
            lat[i] = lat[i] + nn.functional.interpolate(lat[i + 1], size=lat[i].shape[-2:],
                                                        mode="nearest")
        outs = [s(x) for s, x in zip(self.smooth, lat, strict=True)]
        p6 = self.p6(feats[-1])
        return [*outs, p6, self.p7(torch.relu(p6))]


def _head(c: int, convs: int, out: int) -> nn.Sequential:
    layers: list[nn.Module] = []
    for _ in range(convs):
        layers += [nn.Conv2d(c, c, 3, 1, 1), nn.ReLU(inplace=True)]
    layers.append(nn.Conv2d(c, out, 3, 1, 1))
    return nn.Sequential(*layers)


class RetinaNet3D(nn.Module):
    """``forward(x)`` with x (B, 6, H, W) -> (logits (B, N, C), regression (B, N, 8)), N the
    anchors of all levels in :func:`i24_detect.anchors.make_anchors` order."""

    def __init__(self, config: DetectorConfig | None = None) -> None:
        super().__init__()
        self.config = config = config or DetectorConfig()
        self.backbone = _ResNet(config.depth, config.width)
        self.fpn = _FPN(self.backbone.out_channels, config.fpn_channels)
        a, c = config.num_anchors, config.num_classes
        self.cls_head = _head(config.fpn_channels, config.head_convs, a * c)
        self.reg_head = _head(config.fpn_channels, config.head_convs, a * 8)
        prior = 0.01  # RetinaNet's initial foreground probability
        cls_out, reg_out = self.cls_head[-1], self.reg_head[-1]
        assert isinstance(cls_out, nn.Conv2d) and isinstance(reg_out, nn.Conv2d)  # _head's
        assert cls_out.bias is not None and reg_out.bias is not None   # with biases
        nn.init.constant_(cls_out.bias, -math.log((1 - prior) / prior))
        nn.init.zeros_(reg_out.weight)
        nn.init.zeros_(reg_out.bias)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        if x.ndim != 4 or x.shape[1] != 6:
            raise I24Error(f"detector input: expected (B, 6, H, W), got {tuple(x.shape)}")
        levels = self.fpn(self.backbone(x))
        b, c = x.shape[0], self.config.num_classes
        logits = [self.cls_head(p).permute(0, 2, 3, 1).reshape(b, -1, c) for p in levels]
        reg = [self.reg_head(p).permute(0, 2, 3, 1).reshape(b, -1, 8) for p in levels]
        return torch.cat(logits, 1), torch.cat(reg, 1)

    def level_shapes(self, height: int, width: int) -> list[tuple[int, int]]:
        """(rows, cols) of P3..P7 for an input of ``height`` x ``width``."""
        shapes = []
        h, w = height, width
        for _ in range(2):  # stem conv + max pool
            h, w = (h + 1) // 2, (w + 1) // 2
        for _ in range(3):  # C2 -> C3, C4, C5
            h, w = (h + 1) // 2, (w + 1) // 2
            shapes.append((h, w))
        for _ in range(2):
            h, w = (h + 1) // 2, (w + 1) // 2
            shapes.append((h, w))
        return shapes
