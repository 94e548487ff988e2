"""MOTChallenge text files (``frame,id,left,top,width,height,conf,x,y,z``) as an EvalSequence
with image IoU similarity."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from i24_msgs_py.errors import I24Error
from i24_track.metrics.sequence import EvalSequence

__all__ = ["box_iou", "mot_sequence", "read_mot_file"]


def read_mot_file(path: str | Path) -> np.ndarray:
    """(N, 6) rows frame, id, left, top, width, height."""
    try:
        data = np.loadtxt(path, delimiter=",", ndmin=2)
    except (OSError, ValueError) as exc:
        raise I24Error(f"{path}: not a MOTChallenge file ({exc})") from None
    if data.shape[1] < 6:
        raise I24Error(f"{path}: needs at least 6 columns, has {data.shape[1]}")
    return data[:, :6]


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU (N, M) of boxes (left, top, width, height) without the +1 pixel convention."""
    ax0, ay0, ax1, ay1 = a[:, 0], a[:, 1], a[:, 0] + a[:, 2], a[:, 1] + a[:, 3]
    bx0, by0, bx1, by1 = b[:, 0], b[:, 1], b[:, 0] + b[:, 2], b[:, 1] + b[:, 3]
    iw = np.clip(np.minimum(ax1[:, None], bx1[None]) - np.maximum(ax0[:, None], bx0[None]), 0,
                 None)
    ih = np.clip(np.minimum(ay1[:, None], by1[None]) - np.maximum(ay0[:, None], by0[None]), 0,
                 None)
    inter = iw * ih
    union = (a[:, 2] * a[:, 3])[:, None] + (b[:, 2] * b[:, 3])[None] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1), 0.0)


def mot_sequence(gt_path: str | Path, tracker_path: str | Path) -> EvalSequence:
    """Both files as one sequence over the union of their frames."""
    gt, tr = read_mot_file(gt_path), read_mot_file(tracker_path)
    frames = np.union1d(gt[:, 0], tr[:, 0]).astype(int)
    lo, hi = frames.min(initial=1), frames.max(initial=0)
    gids, tids, sims = [], [], []
    for f in range(lo, hi + 1):
        g, t = gt[gt[:, 0] == f], tr[tr[:, 0] == f]
        gids.append(g[:, 1].astype(int))
        tids.append(t[:, 1].astype(int))
        sims.append(box_iou(g[:, 2:6], t[:, 2:6]))
    return EvalSequence.from_raw(gids, tids, sims)
