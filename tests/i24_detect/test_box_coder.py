"""Box parameters and anchor-relative targets (eq. 29-31)."""

from __future__ import annotations

import torch

from i24_detect.box_coder import (
    SIGNS,
    box_params,
    corners_from_params,
    decode,
    enclosing_boxes,
    encode,
)


def _parallelepipeds(n: int, seed: int = 0) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    params = torch.cat([torch.rand(n, 2, generator=g) * 900,
                        (torch.rand(n, 6, generator=g) - 0.5) * 120], dim=1)
    return corners_from_params(params.double())


def test_signs_follow_the_corner_names() -> None:
    # fbr: front, right, bottom; btl: back, left, top
    assert SIGNS[0].tolist() == [1.0, 1.0, -1.0]
    assert SIGNS[7].tolist() == [-1.0, -1.0, 1.0]


def test_decode_encode_is_the_identity() -> None:
    boxes = _parallelepipeds(50)
    anchors = torch.tensor([[100.0, 80, 164, 112]]).double().repeat(50, 1)
    torch.testing.assert_close(decode(encode(boxes, anchors), anchors), boxes)
    torch.testing.assert_close(corners_from_params(box_params(boxes)), boxes)


def test_targets_are_in_anchor_units() -> None:
    anchors = torch.tensor([[0.0, 0, 40, 20]])
    params = torch.tensor([[30.0, 20, 8, 2, 4, 4, 0, -10]])  # centre 10 px right, 10 px down
    t = encode(corners_from_params(params), anchors)
    torch.testing.assert_close(t, torch.tensor([[0.25, 0.5, 0.2, 0.1, 0.1, 0.2, 0.0, -0.5]]))


def test_enclosing_box() -> None:
    c = torch.tensor([[[1.0, 5], [3, 2], [4, 9], [0, 7], [2, 2], [2, 3], [3, 3], [1, 1]]])
    assert enclosing_boxes(c).tolist() == [[0.0, 1.0, 4.0, 9.0]]
