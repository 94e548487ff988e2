"""Running a trained detector on frames: batching, decoding, score threshold, NMS (plain
torch), boxes back in full-resolution pixels."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from i24_detect.anchors import box_iou, make_anchors
from i24_detect.box_coder import decode, enclosing_boxes
from i24_detect.checkpoint import load_checkpoint

__all__ = ["DEFAULT_SCORE", "Detections", "Detector", "nms", "to_tensor"]

#: confidence threshold: the best roadway F1 of the shipped model on its training bag
DEFAULT_SCORE = 0.3


@dataclass(frozen=True, eq=False)
class Detections:
    """One frame's boxes.  corners: (K, 8, 2) px; classes: (K,) uint8; confidences: (K,)."""

    corners: np.ndarray
    classes: np.ndarray
    confidences: np.ndarray


def nms(boxes: torch.Tensor, scores: torch.Tensor, iou: float) -> torch.Tensor:
    """Indices kept by greedy non-maximum suppression of (K, 4) boxes, best first."""
    order = scores.argsort(descending=True)
    boxes = boxes[order]
    overlap = box_iou(boxes, boxes) > iou
    keep = torch.ones(len(boxes), dtype=torch.bool)
    for i in range(len(boxes)):
        if keep[i]:
            keep[i + 1:] &= ~overlap[i, i + 1:]
    return order[keep]


def to_tensor(images: np.ndarray) -> torch.Tensor:
    """(B, h, w, 6) uint8 -> (B, 6, h, w) float in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2).float() / 255.0


class Detector:
    """A checkpoint ready to run: ``detect(inputs, scale)``."""

    def __init__(self, checkpoint: str | Path, device: str = "cpu", score: float = DEFAULT_SCORE,
                 nms_iou: float = 0.5, max_boxes: int = 300) -> None:
        self.model, self.input_size, self.extra = load_checkpoint(checkpoint, device)
        self.device = device
        self.score, self.nms_iou, self.max_boxes = score, nms_iou, max_boxes
        w, h = self.input_size
        self.anchors = make_anchors(self.model.config, self.model.level_shapes(h, w)).to(device)

    @torch.no_grad()
    def detect(self, inputs: np.ndarray, scale: float = 1.0) -> list[Detections]:
        """Boxes of (B, h, w, 6) network inputs; corners divided by ``scale`` (the factor the
        frames were resized by) to give original pixels."""
        logits, reg = self.model(to_tensor(inputs).to(self.device))
        probs = logits.sigmoid()
        out = []
        for b in range(len(inputs)):
            conf, cls = probs[b].max(dim=1)
            sel = torch.nonzero(conf >= self.score).squeeze(1)
            corners = decode(reg[b][sel], self.anchors[sel])
            keep = nms(enclosing_boxes(corners), conf[sel], self.nms_iou)[: self.max_boxes]
            out.append(Detections((corners[keep] / scale).cpu().numpy().astype(np.float64),
                                  cls[sel][keep].cpu().numpy().astype(np.uint8),
                                  conf[sel][keep].cpu().numpy().astype(np.float32)))
        return out
