"""Bird's-eye IoU: hand-computed answers and agreement with a brute-force grid."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from i24_track.iou import intervals, pairwise_iou


def test_known_answers() -> None:
    # EB box from x=0 to 10, WB box from x=15 back to 5; both 2 ft wide at y=0 and y=1
    a = intervals(np.array([0.0]), np.array([0.0]), np.array([10.0]), np.array([2.0]),
                  np.array([1]))
    b = intervals(np.array([15.0, 100.0]), np.array([1.0, 0.0]), np.array([10.0, 5.0]),
                  np.array([2.0, 2.0]), np.array([-1, 1]))
    iou = pairwise_iou(a, b)
    # overlap x 5..10 (5 ft) x y 0..1 (1 ft) = 5; union 20 + 20 - 5 = 35
    np.testing.assert_allclose(iou, [[5 / 35, 0.0]])
    assert pairwise_iou(a, a)[0, 0] == 1.0  # no +1 pixel convention


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 60), st.integers(0, 60), st.integers(0, 2**31))
def test_gated_equals_brute_force(n: int, m: int, seed: int) -> None:
    rng = np.random.default_rng(seed)

    def boxes(k: int) -> tuple[np.ndarray, ...]:
        return intervals(rng.uniform(0, 300, k), rng.uniform(-30, 30, k), rng.uniform(5, 70, k),
                         rng.uniform(3, 9, k), rng.choice([-1, 1], k))

    a, b = boxes(n), boxes(m)
    ix = np.minimum(a[1][:, None], b[1][None]) - np.maximum(a[0][:, None], b[0][None])
    iy = np.minimum(a[3][:, None], b[3][None]) - np.maximum(a[2][:, None], b[2][None])
    inter = np.clip(ix, 0, None) * np.clip(iy, 0, None)
    area_a, area_b = (a[1] - a[0]) * (a[3] - a[2]), (b[1] - b[0]) * (b[3] - b[2])
    brute = inter / (area_a[:, None] + area_b[None] - inter)
    np.testing.assert_allclose(pairwise_iou(a, b), brute.reshape(n, m), atol=1e-12)
