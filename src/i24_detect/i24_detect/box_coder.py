"""3D boxes in pixels <-> the regression targets of each anchor (seed eq. 29-31).

A box is 8 image corners in the project's order (fbr, fbl, bbr, bbl, ftr, ftl, btr, btl).
Its parameters are the centre ``c`` and three vectors: ``l`` (back -> front), ``w``
(left -> right) and ``h`` (bottom -> top), each the difference of the means of the
corresponding four corners.  Decoding puts corner k at ``c + (s_l l + s_w w + s_h h) / 2``
with signs from its name, exact for a parallelepiped (an image box far from the camera) and
the least-squares fit otherwise.  Relative to an anchor (centre a, size (a_w, a_h)), x
components are divided by a_w and y components by a_h:
``t = [(c_x - a_x) / a_w, (c_y - a_y) / a_h, l_x / a_w, l_y / a_h, w_x / a_w, ...]``.
"""

from __future__ import annotations

import torch

from i24_msgs_py.arrays import CORNER_NAMES

__all__ = [
    "SIGNS",
    "box_params",
    "corners_from_params",
    "decode",
    "enclosing_boxes",
    "encode",
]

#: (8, 3) signs of (l, w, h) per corner: front +, right +, top +
SIGNS = torch.tensor([[1.0 if n[0] == "f" else -1.0, 1.0 if n[2] == "r" else -1.0,
                       1.0 if n[1] == "t" else -1.0] for n in CORNER_NAMES])


def box_params(corners: torch.Tensor) -> torch.Tensor:
    """(..., 8, 2) corners -> (..., 8) [c_x, c_y, l_x, l_y, w_x, w_y, h_x, h_y] px."""
    s = SIGNS.to(corners)
    c = corners.mean(dim=-2)
    vec = torch.einsum("kj,...kd->...jd", s, corners) / 4.0  # mean(+) - mean(-)
    return torch.cat([c, vec.flatten(-2)], dim=-1)


def corners_from_params(params: torch.Tensor) -> torch.Tensor:
    """(..., 8) parameters -> (..., 8, 2) corners."""
    c = params[..., None, 0:2]
    vec = params[..., 2:8].unflatten(-1, (3, 2))
    return c + torch.einsum("kj,...jd->...kd", SIGNS.to(params), vec) / 2.0


def _scale(anchors: torch.Tensor) -> torch.Tensor:
    """(N, 4) anchors x1, y1, x2, y2 -> (N, 8) divisors [a_w, a_h] * 4."""
    wh = anchors[:, 2:4] - anchors[:, 0:2]
    return wh.repeat(1, 4)


def encode(corners: torch.Tensor, anchors: torch.Tensor) -> torch.Tensor:
    """(N, 8, 2) corners and (N, 4) anchors -> (N, 8) targets."""
    p = box_params(corners)
    centre = (anchors[:, 0:2] + anchors[:, 2:4]) / 2
    p = torch.cat([p[:, 0:2] - centre, p[:, 2:]], dim=1)
    return p / _scale(anchors)


def decode(targets: torch.Tensor, anchors: torch.Tensor) -> torch.Tensor:
    """(..., N, 8) targets and (N, 4) anchors -> (..., N, 8, 2) corners px."""
    p = targets * _scale(anchors)
    centre = (anchors[:, 0:2] + anchors[:, 2:4]) / 2
    p = torch.cat([p[..., 0:2] + centre, p[..., 2:]], dim=-1)
    return corners_from_params(p)


def enclosing_boxes(corners: torch.Tensor) -> torch.Tensor:
    """(..., 8, 2) corners -> (..., 4) x1, y1, x2, y2 of the enclosing 2D box."""
    return torch.cat([corners.amin(dim=-2), corners.amax(dim=-2)], dim=-1)
