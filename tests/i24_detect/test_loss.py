"""Loss terms: zero for a perfect prediction, positive otherwise; the VP term's range; a few
training steps lower the loss."""

from __future__ import annotations

import math

import numpy as np
import torch

from i24_detect.anchors import make_anchors
from i24_detect.box_coder import corners_from_params, encode
from i24_detect.dataset import Sample
from i24_detect.loss import detection_loss, focal_loss, giou_loss, vp_loss
from i24_detect.model import DetectorConfig
from i24_detect.train import TrainConfig, train

CFG = DetectorConfig(width=0.25, fpn_channels=16, head_convs=1,
                     anchor_sizes=(12.0, 24.0, 48.0, 96.0, 192.0))


def test_giou_zero_when_equal_positive_otherwise() -> None:
    a = torch.tensor([[0.0, 0, 10, 10], [0, 0, 10, 10], [0, 0, 10, 10]])
    b = torch.tensor([[0.0, 0, 10, 10], [5, 0, 15, 10], [20, 20, 30, 30]])
    out = giou_loss(a, b)
    assert out[0] == 0 and 0 < out[1] < 1 < out[2] < 2
    assert math.isclose(float(out[1]), 1 - 1 / 3, abs_tol=1e-6)  # IoU 1/3, hull = union


def test_focal_loss_small_for_confident_right_answers() -> None:
    t = torch.tensor([[1.0, 0.0]])
    good, bad = focal_loss(torch.tensor([[9.0, -9.0]]), t), focal_loss(
        torch.tensor([[-9.0, 9.0]]), t)
    assert good < 1e-6 < bad


def test_vp_term_is_0_aligned_and_1_orthogonal() -> None:
    vps = torch.tensor([[1.0, 0, 0], [0, 1, 0], [1000.0, 1000, 1]])  # x, y at infinity; a point
    centre = torch.tensor([100.0, 100.0])
    to_point = torch.tensor([900.0, 900.0])
    aligned = torch.cat([centre, torch.tensor([30.0, 0]), torch.tensor([0.0, -12]),
                         to_point / 100])[None]
    ortho = torch.cat([centre, torch.tensor([0.0, 30]), torch.tensor([12.0, 0]),
                       torch.tensor([9.0, -9.0])])[None]
    assert float(vp_loss(aligned, vps)) < 1e-6
    assert math.isclose(float(vp_loss(ortho, vps)), 1.0, abs_tol=1e-6)


def _scene(h: int = 96, w: int = 160) -> tuple[torch.Tensor, torch.Tensor, list]:
    anchors = make_anchors(CFG, [(12, 20), (6, 10), (3, 5), (2, 3), (1, 2)])
    params = torch.tensor([[50.0, 40, 20, 4, 3, -8, 0, -10], [110, 60, -18, 3, 2, 9, 0, -9]])
    boxes = corners_from_params(params)
    return anchors, boxes, [(boxes, torch.tensor([0, 2]))]


def test_detection_loss_zero_for_the_perfect_prediction() -> None:
    anchors, boxes, truth = _scene()
    from i24_detect.anchors import assign
    from i24_detect.box_coder import enclosing_boxes

    idx = assign(anchors, enclosing_boxes(boxes))
    pos = idx >= 0
    reg = torch.zeros(1, len(anchors), 8)
    reg[0, pos] = encode(boxes[idx[pos]], anchors[pos])
    logits = torch.full((1, len(anchors), CFG.num_classes), -30.0)
    logits[0, pos, truth[0][1][idx[pos]]] = 30.0
    vps = torch.tensor([[1.0, 0.2, 0], [0.1, 1, 0], [0, -1.0, 0]])
    perfect = detection_loss(logits, reg, anchors, truth, [None])
    assert float(perfect.total) < 1e-6 and float(perfect.giou) < 1e-6
    worse = detection_loss(logits, reg + 0.1, anchors, truth, [vps])
    assert worse.giou > 0 and worse.corners > 0 and worse.vp > 0
    wrong = detection_loss(-logits, reg, anchors, truth, [None])
    assert wrong.focal > 1.0


def test_a_few_steps_on_four_frames_lower_the_loss(tmp_path) -> None:
    rng = np.random.default_rng(0)
    samples = []
    for k in range(4):
        img = rng.integers(80, 110, (96, 160, 6), dtype=np.uint8)
        params = np.array([[40.0 + 20 * k, 40, 16, 3, 2, -7, 0, -9]])
        corners = corners_from_params(torch.from_numpy(params)).numpy().astype(np.float32)
        pts = corners[0].round().astype(int)
        import cv2

        for c in (slice(0, 3), slice(3, 6)):
            layer = np.ascontiguousarray(img[..., c])
            cv2.fillConvexPoly(layer, cv2.convexHull(pts), (200, 60, 60))
            img[..., c] = layer
        samples.append(Sample("C", k, img, corners, np.array([0]), None))
    cfg = TrainConfig(minutes=5, max_steps=1, batch=4, lr=2e-3, warmup_steps=1, threads=1)
    first = train(samples, CFG, cfg, tmp_path / "a.pt", progress=False)["total"]
    cfg = TrainConfig(minutes=5, max_steps=30, batch=4, lr=2e-3, warmup_steps=1, threads=1)
    last = train(samples, CFG, cfg, tmp_path / "b.pt", progress=False)["total"]
    assert last < 0.7 * first
