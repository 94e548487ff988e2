"""The detector's loss (seed eq. 32-33):

``L = L_GIoU(enclosing 2D boxes) + 2 * MSE(corners) + L_focal + 1/3 * L_VP``

over the anchors assigned to truth boxes (focal loss over every non-ignored anchor), each
term normalized by the number of positives.  Corners are compared in anchor units (x / a_w,
y / a_h) so near and far vehicles weigh alike.  The vanishing-point term (eq. 33) asks each
predicted box's l, w and h vectors to point at the camera's three vanishing points:
``1 - |cos|`` of the angle between the vector and the line from the box centre to the point,
0 when aligned and 1 when orthogonal, averaged over the three.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch.nn import functional

from i24_detect.anchors import assign
from i24_detect.box_coder import box_params, decode, enclosing_boxes

__all__ = ["LossTerms", "detection_loss", "focal_loss", "giou_loss", "vp_loss"]


@dataclass(frozen=True)
class LossTerms:
    total: torch.Tensor
    focal: torch.Tensor
    giou: torch.Tensor
    corners: torch.Tensor
    vp: torch.Tensor

    def items(self) -> dict[str, float]:
        return {k: float(getattr(self, k).detach()) for k in ("total", "focal", "giou", "corners",
                                                              "vp")}


def focal_loss(logits: torch.Tensor, targets: torch.Tensor, alpha: float = 0.25,
               gamma: float = 2.0) -> torch.Tensor:
    """Sum of the sigmoid focal loss over (N, C) logits and 0/1 targets."""
    p = torch.sigmoid(logits)
    ce = functional.binary_cross_entropy_with_logits(logits, targets, reduction="none")
    p_t = p * targets + (1 - p) * (1 - targets)
    a_t = alpha * targets + (1 - alpha) * (1 - targets)
    return (a_t * (1 - p_t) ** gamma * ce).sum()


def giou_loss(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """(N,) 1 - GIoU of paired (N, 4) boxes x1, y1, x2, y2."""
    lt, rb = torch.maximum(a[:, :2], b[:, :2]), torch.minimum(a[:, 2:], b[:, 2:])
    inter = (rb - lt).clamp(min=0).prod(-1)
    area = lambda x: (x[:, 2:] - x[:, :2]).clamp(min=0).prod(-1)  # noqa: E731
    union = area(a) + area(b) - inter
    hull = (torch.maximum(a[:, 2:], b[:, 2:]) - torch.minimum(a[:, :2], b[:, :2])).prod(-1)
    iou = inter / union.clamp(min=1e-9)
    return 1 - (iou - (hull - union) / hull.clamp(min=1e-9))


def vp_loss(params: torch.Tensor, vps: torch.Tensor) -> torch.Tensor:
    """(N,) eq. 33 for box parameters (N, 8) and homogeneous vanishing points (3, 3): rows
    for l, w, h; a point at infinity (w = 0) is a direction."""
    centre = params[:, None, 0:2]                       # (N, 1, 2)
    vec = params[:, 2:8].unflatten(-1, (3, 2))          # (N, 3, 2)
    to_vp = vps[None, :, 0:2] - centre * vps[None, :, 2:3]  # homogeneous: direction
    cos = (vec * to_vp).sum(-1) / (vec.norm(dim=-1) * to_vp.norm(dim=-1)).clamp(min=1e-9)
    return (1 - cos.abs()).mean(-1)


def detection_loss(logits: torch.Tensor, regression: torch.Tensor, anchors: torch.Tensor,
                   truth: list[tuple[torch.Tensor, torch.Tensor]],
                   vps: list[torch.Tensor | None]) -> LossTerms:
    """Batch loss.  logits (B, N, C), regression (B, N, 8); truth per image: corners (M, 8, 2)
    px and classes (M,); vps per image: (3, 3) or None (no VP term)."""
    zero = logits.sum() * 0
    focal, giou, corners, vp = zero, zero, zero, zero
    positives = 0
    for b, (boxes, classes) in enumerate(truth):
        idx = assign(anchors, enclosing_boxes(boxes)) if len(boxes) else \
            torch.full((len(anchors),), -1, dtype=torch.long)
        valid, pos = idx >= -1, idx >= 0
        target = torch.zeros_like(logits[b])
        target[pos, classes[idx[pos]].long()] = 1.0
        focal = focal + focal_loss(logits[b][valid], target[valid])
        n = int(pos.sum())
        if n == 0:
            continue
        positives += n
        a = anchors[pos]
        pred = decode(regression[b][pos], a)
        gt = boxes[idx[pos]]
        giou = giou + giou_loss(enclosing_boxes(pred), enclosing_boxes(gt)).sum()
        scale = (a[:, 2:4] - a[:, 0:2])[:, None, :]
        corners = corners + ((pred - gt) / scale).pow(2).mean(dim=(1, 2)).sum()
        vps_b = vps[b]
        if vps_b is not None:
            vp = vp + vp_loss(box_params(pred), vps_b).sum()
    norm = max(positives, 1)
    focal, giou, corners, vp = focal / norm, giou / norm, corners / norm, vp / norm
    return LossTerms(giou + 2 * corners + focal + vp / 3, focal, giou, corners, vp)
