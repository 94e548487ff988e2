"""RetinaNet anchors over the FPN levels, and their assignment to truth boxes."""

from __future__ import annotations

import torch

from i24_detect.model import DetectorConfig

__all__ = ["assign", "box_iou", "make_anchors"]

_STRIDES = (8, 16, 32, 64, 128)


def make_anchors(config: DetectorConfig, shapes: list[tuple[int, int]]) -> torch.Tensor:
    """(N, 4) x1, y1, x2, y2 px: per level (row-major cells), per cell the ratios x scales,
    in the order of the heads' outputs."""
    out = []
    for (rows, cols), stride, size in zip(shapes, _STRIDES, config.anchor_sizes, strict=True):
        wh = torch.tensor([[size * s / r ** 0.5, size * s * r ** 0.5]
                           for r in config.ratios for s in config.scales])  # (A, 2)
        ys, xs = torch.meshgrid(torch.arange(rows), torch.arange(cols), indexing="ij")
        centre = torch.stack([xs, ys], -1).reshape(-1, 1, 2).float() * stride + stride / 2
        out.append(torch.cat([centre - wh / 2, centre + wh / 2], -1).reshape(-1, 4))
    return torch.cat(out)


def box_iou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(N, 4) x (M, 4) -> (N, M) IoU of axis-aligned boxes (no +1 pixel convention)."""
    lt = torch.maximum(a[:, None, :2], b[None, :, :2])
    rb = torch.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = (rb - lt).clamp(min=0).prod(-1)
    area_a = (a[:, 2:] - a[:, :2]).clamp(min=0).prod(-1)
    area_b = (b[:, 2:] - b[:, :2]).clamp(min=0).prod(-1)
    return inter / (area_a[:, None] + area_b[None, :] - inter).clamp(min=1e-9)


def assign(anchors: torch.Tensor, boxes: torch.Tensor, positive: float = 0.5,
           negative: float = 0.4) -> torch.Tensor:
    """(N,) index of each anchor's truth box, -1 background, -2 ignored.  An anchor is
    positive at IoU >= ``positive``, and every truth box keeps its best anchor."""
    n = len(anchors)
    if len(boxes) == 0:
        return torch.full((n,), -1, dtype=torch.long)
    iou = box_iou(anchors, boxes)
    best, idx = iou.max(dim=1)
    out = torch.where(best >= positive, idx, torch.where(best < negative, -1, -2))
    top_iou, top = iou.max(dim=0)  # each truth's best anchor, if it overlaps one at all
    hit = top_iou > 0
    out[top[hit]] = torch.arange(len(boxes))[hit]
    return out
