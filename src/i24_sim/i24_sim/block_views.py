"""What one camera sees over a block of frames, in one vectorized pass (corridor scale).

:func:`~i24_sim.views.project_view` rasterizes every box of one frame to find how much of
it nearer boxes hide (exact on a 1/4-resolution mask, a few microseconds a box); over the
whole instrument hour (~10^8 boxes) that is hours.  Here the hidden share is estimated from
the boxes' image rectangles instead: box ``i`` (drawn far to near) is hidden by each nearer
box ``j`` of the same frame by ``o_ij = area(rect_i & rect_j) / area(rect_i)``, the hidden
parts taken as independent, ``visible_i = prod_j (1 - o_ij)`` (the ``occlusion: boxes``
model of the scenario's ``detections`` section).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["BlockView", "project_block"]

#: A box is drawn when every corner lies at least this far in front of the camera (ft).
MIN_DEPTH_FT = 1.0


@dataclass(frozen=True)
class BlockView:
    """The truth boxes of one camera over a block of frames, sorted by frame.

    Attributes:
        frame: (M,) frame index within the block of each box.
        rows: (M,) indices into the block's truth rows.
        corners: (M, 8, 2) px.
        range_ft: (M,) horizontal distance from the camera to the box's ground centre.
        visible: (M,) estimated share of the box not hidden by nearer boxes, in [0, 1].
        n_frames: frames in the block.
    """

    frame: np.ndarray
    rows: np.ndarray
    corners: np.ndarray
    range_ft: np.ndarray
    visible: np.ndarray
    n_frames: int

    def __post_init__(self) -> None:
        m = len(self.frame)
        for name in ("rows", "corners", "range_ft", "visible"):
            if len(getattr(self, name)) != m:
                raise ValueError(f"BlockView.{name}: {len(getattr(self, name))} rows, not {m}")
        if m and not (np.diff(self.frame) >= 0).all():
            raise ValueError("BlockView.frame: not sorted")

    def __len__(self) -> int:
        return len(self.frame)


def project_block(k: np.ndarray, rot: np.ndarray, trans: np.ndarray, size: tuple[int, int],
                  corners_world: np.ndarray, frame: np.ndarray, x: np.ndarray,
                  direction: np.ndarray, extent: dict[int, tuple[float, float, float, float]]
                  ) -> BlockView:
    """Project candidate boxes of a block into one camera.

    Args:
        k: (3, 3) intrinsics.  rot: (F, 3, 3), trans: (F, 3) extrinsics per frame.
        size: (width, height) px.
        corners_world: (N, 8, 3) state plane ft of the candidate boxes; frame: (N,) their
            frame in the block (0..F-1, sorted); x, direction: (N,) roadway x ft and +-1.
        extent: the camera-sides' roadway extents; truth boxes are the drawn boxes wholly
            inside the image whose x lies in their direction's extent.
    """
    width, height = size
    cam = np.matmul(corners_world, rot.transpose(0, 2, 1)[frame]) + trans[frame][:, None, :]
    depth = cam[..., 2]
    pix = cam @ k.T
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = pix[..., :2] / pix[..., 2:3]
    lo, hi = uv.min(axis=1), uv.max(axis=1)                                   # (N, 2)
    drawn = ((depth > MIN_DEPTH_FT).all(axis=1) & (hi[:, 0] >= 0) & (hi[:, 1] >= 0)
             & (lo[:, 0] < width) & (lo[:, 1] < height))
    idx = np.flatnonzero(drawn)
    mean_depth = depth[idx].mean(axis=1)
    idx = idx[np.lexsort((-mean_depth, frame[idx]))]          # per frame, far first
    visible = _visible_share(frame[idx], lo[idx], hi[idx], width, height)
    inside = (lo[idx] >= 0).all(axis=1) & (hi[idx, 0] < width) & (hi[idx, 1] < height)
    in_extent = np.zeros(len(idx), bool)
    for d, (x0, x1, _, _) in extent.items():
        in_extent |= (direction[idx] == d) & (x[idx] >= x0) & (x[idx] <= x1)
    keep = idx[inside & in_extent]
    centre = -np.einsum("fji,fj->fi", rot, trans)                             # (F, 3)
    ground = corners_world[keep, :4, :2].mean(axis=1)
    rng_ft = np.linalg.norm(ground - centre[frame[keep], :2], axis=1)
    return BlockView(frame[keep], keep, uv[keep], rng_ft, visible[inside & in_extent],
                     len(rot))


def _visible_share(frame: np.ndarray, lo: np.ndarray, hi: np.ndarray, width: int,
                   height: int) -> np.ndarray:
    """Per drawn box (sorted by frame, far first within one), the share of its image
    rectangle (clipped to the image) not covered by the nearer boxes' rectangles."""
    n = len(frame)
    if n == 0:
        return np.zeros(0)
    lo = np.clip(lo, 0, [width, height])
    hi = np.clip(hi, 0, [width, height])
    starts = np.flatnonzero(np.r_[True, frame[1:] != frame[:-1]])
    counts = np.diff(np.r_[starts, n])
    slot = np.arange(n) - np.repeat(starts, counts)                # position within frame
    g = int(counts.max())
    # padding slots: lo +inf, hi -inf, so their overlap with anything clips to exactly 0
    rects = np.empty((len(starts), g, 4))
    rects[:, :, :2], rects[:, :, 2:] = np.inf, -np.inf
    group = np.repeat(np.arange(len(starts)), counts)
    rects[group, slot] = np.column_stack([lo, hi])
    ix = (np.minimum(rects[:, :, None, 2], rects[:, None, :, 2])
          - np.maximum(rects[:, :, None, 0], rects[:, None, :, 0]))
    iy = (np.minimum(rects[:, :, None, 3], rects[:, None, :, 3])
          - np.maximum(rects[:, :, None, 1], rects[:, None, :, 1]))
    np.clip(ix, 0, None, out=ix)
    np.clip(iy, 0, None, out=iy)
    inter = np.multiply(ix, iy, out=ix)                                      # (G, g, g)
    area = np.maximum((hi - lo).prod(axis=1), 1.0)
    share = inter[group, slot]                                               # (n, g)
    share /= area[:, None]
    np.clip(share, 0.0, 1.0, out=share)
    kept = np.subtract(1.0, share, out=share)                 # the share left uncovered
    kept[np.arange(g)[None, :] <= slot[:, None]] = 1.0       # only nearer boxes hide
    return np.prod(kept, axis=1)
