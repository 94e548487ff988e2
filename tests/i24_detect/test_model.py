"""Architecture: 6-channel input, depths 18/34/50, anchors line up with the heads."""

from __future__ import annotations

import pytest
import torch

from i24_detect.anchors import assign, box_iou, make_anchors
from i24_detect.model import DetectorConfig, RetinaNet3D
from i24_msgs_py.errors import I24Error


@pytest.mark.parametrize("depth", [18, 34, 50])
def test_depths_take_six_channels(depth: int) -> None:
    cfg = DetectorConfig(depth=depth, width=0.25, fpn_channels=16, head_convs=1)
    model = RetinaNet3D(cfg).eval()
    assert model.backbone.stem[0].in_channels == 6
    with torch.no_grad():
        logits, reg = model(torch.rand(1, 6, 135, 240))
    n = len(make_anchors(cfg, model.level_shapes(135, 240)))
    assert logits.shape == (1, n, cfg.num_classes) and reg.shape == (1, n, 8)


@pytest.mark.parametrize(("h", "w"), [(270, 480), (540, 960), (101, 203)])
def test_level_shapes_match_the_features(h: int, w: int) -> None:
    model = RetinaNet3D(DetectorConfig(width=0.25, fpn_channels=16, head_convs=1)).eval()
    with torch.no_grad():
        feats = model.fpn(model.backbone(torch.rand(1, 6, h, w)))
    assert [tuple(f.shape[-2:]) for f in feats] == model.level_shapes(h, w)


def test_bad_input_and_config() -> None:
    model = RetinaNet3D(DetectorConfig(width=0.25, fpn_channels=16, head_convs=1))
    with pytest.raises(I24Error, match=r"\(B, 6, H, W\)"):
        model(torch.rand(1, 3, 64, 64))
    with pytest.raises(I24Error, match="depth"):
        DetectorConfig(depth=101)


def test_iou_and_assignment() -> None:
    a = torch.tensor([[0.0, 0, 10, 10], [5, 5, 15, 15], [100, 100, 110, 110]])
    b = torch.tensor([[0.0, 0, 10, 10], [200.0, 200, 201, 201]])
    iou = box_iou(a, b)
    assert iou[0, 0] == 1 and abs(float(iou[1, 0]) - 25 / 175) < 1e-6
    idx = assign(a, b)
    assert idx[0] == 0 and idx[1] == -1  # 0.14 < 0.4: background
    assert (idx == 1).sum() == 0          # a box no anchor overlaps takes none
    idx = assign(a, torch.tensor([[100.0, 100, 104, 104]]))
    assert idx[2] == 0                    # IoU 0.16 < 0.5, yet its best anchor is kept
