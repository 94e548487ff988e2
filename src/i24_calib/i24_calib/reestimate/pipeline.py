"""Re-estimation of a bag's homographies, per camera-side, by one of the seed's methods.

``reference`` (the calibration as it is), ``sift`` (App. 2.5: the reference moved by the
SIFT-FLANN image-to-image homography of each instant), ``static`` (2.3), ``dynamic`` (2.4) and
``online`` (causal).  ``sift`` and the lane-marking methods share one pass over the
backgrounds: SIFT-FLANN match, then rediscovery (:mod:`.rediscover`).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from i24_calib.calibration import Calibration, CameraSide
from i24_calib.reestimate.background import Background, BackgroundConfig, backgrounds_from_bag
from i24_calib.reestimate.image_match import MatchConfig, MatchRejected, SiftMatcher
from i24_calib.reestimate.rediscover import (
    InstantEstimate,
    Labels,
    RediscoveryConfig,
    rediscover,
    reference_areas,
)
from i24_calib.reestimate.series import nearest_intervals, records
from i24_calib.reestimate.smoothing import (
    LocalFrame,
    OnlineSmoother,
    SmoothingConfig,
    dynamic_series,
    static_estimate,
)
from i24_msgs_py.arrays import HomographyRecord, HomographySource
from i24_msgs_py.errors import I24Error

__all__ = ["METHODS", "ReestimationConfig", "SideEstimates", "SideTracker", "estimate_side",
           "estimate_sides", "labels_of", "reestimate", "series_for"]

METHODS = ("reference", "sift", "static", "dynamic", "online")
_SOURCE = {"reference": HomographySource.REFERENCE, "sift": HomographySource.SIFT,
           "static": HomographySource.STATIC, "dynamic": HomographySource.DYNAMIC,
           "online": HomographySource.ONLINE}
_NS = 1_000_000_000


def _online_background() -> BackgroundConfig:
    return BackgroundConfig(window_s=20.0, overlap=0.5, min_frames=10)


@dataclass(frozen=True)
class ReestimationConfig:
    """Every stage's parameters.  ``background`` is the seed's (1 minute, 50 % overlap) for the
    offline methods; ``online_background`` is shorter (20 s) because a causal estimate can
    only use a window once it has closed: half a window of lag, on top of the smoothing."""

    background: BackgroundConfig = field(default_factory=BackgroundConfig)
    online_background: BackgroundConfig = field(default_factory=_online_background)
    match: MatchConfig = field(default_factory=MatchConfig)
    rediscovery: RediscoveryConfig = field(default_factory=RediscoveryConfig)
    smoothing: SmoothingConfig = field(default_factory=SmoothingConfig)


@dataclass
class SideEstimates:
    """One camera-side's instants.

    Attributes:
        side: the reference side.  instants: accepted lane-marking estimates, in time order.
        available_ns: per instant, when it could be known (its background's end).
        sift: (stamp ns, H) of every instant whose SIFT-FLANN match passed the limits.
        tried: backgrounds examined.  rejected: discarded instants by reason.
        span_ns: (first background's start, last background's end).
    """

    side: CameraSide
    instants: list[InstantEstimate] = field(default_factory=list)
    available_ns: list[int] = field(default_factory=list)
    sift: list[tuple[int, np.ndarray]] = field(default_factory=list)
    tried: int = 0
    rejected: Counter = field(default_factory=Counter)
    span_ns: tuple[int, int] = (0, 0)


def labels_of(side: CameraSide) -> Labels:
    """The side's correspondences as re-estimation labels (an error if it has none)."""
    if side.image_pts is None or side.state_pts is None or len(side.image_pts) < 4:
        raise I24Error(f"{side.name}: no labeled correspondences (image_pts / state_pts) to "
                       "rediscover; re-estimation needs them in the calibration")
    return Labels(side.image_pts, side.state_pts)


class SideTracker:
    """Streaming per-side state: the reference background's SIFT keypoints and marking
    areas; :meth:`process` turns each new background into an instant (or a counted reject)."""

    def __init__(self, side: CameraSide, reference: Background, config: ReestimationConfig
                 ) -> None:
        if not side.valid:
            raise I24Error(f"{side.name}: the reference homography is undefined")
        self.config = config
        self.labels = labels_of(side)
        self.matcher = SiftMatcher(reference.image, config.match)
        self.ref_area = reference_areas(reference.image, self.labels, config.rediscovery)
        self.out = SideEstimates(side)

    def process(self, bg: Background) -> InstantEstimate | None:
        out, side = self.out, self.out.side
        out.tried += 1
        out.span_ns = (out.span_ns[0] or bg.start_ns, bg.end_ns)
        try:
            match = self.matcher.match(bg.image)
        except MatchRejected as exc:
            out.rejected[exc.reason] += 1
            return None
        out.sift.append((bg.center_ns, side.h @ np.linalg.inv(match.g)))
        try:
            est = rediscover(bg.image, bg.center_ns, match.g, self.labels, self.ref_area,
                             side.h, self.config.rediscovery)
        except MatchRejected as exc:
            out.rejected[exc.reason] += 1
            return None
        out.instants.append(est)
        out.available_ns.append(bg.end_ns)
        return est


def estimate_side(side: CameraSide, backgrounds: Sequence[Background],
                  config: ReestimationConfig) -> SideEstimates:
    """Every instant of one side; the first background is the reference frame."""
    if not backgrounds:
        raise I24Error(f"{side.name}: no backgrounds (no frames of {side.camera_id} in the bag)")
    tracker = SideTracker(side, backgrounds[0], config)
    for bg in backgrounds:
        tracker.process(bg)
    return tracker.out


def series_for(method: str, est: SideEstimates, start_ns: int, end_ns: int,
               config: ReestimationConfig) -> list[HomographyRecord]:
    """The records of ``method`` for one side over [start, end]."""
    side, source = est.side, _SOURCE[method]
    if side.image_pts is None or side.state_pts is None:
        raise I24Error(f"side {side.name}: no correspondences to re-estimate from")
    frame = LocalFrame.from_points(side.image_pts, side.state_pts)
    hs = np.array([e.h for e in est.instants]).reshape(-1, 3, 3)
    stamps = np.array([e.stamp_ns for e in est.instants], np.int64)
    if method == "reference":
        return records(side, side.h[None], [(start_ns, 0)], source)
    if method == "sift":
        if not est.sift:
            return []
        st = np.array([s for s, _ in est.sift], np.int64)
        return records(side, np.array([h for _, h in est.sift]), nearest_intervals(st, start_ns),
                       source)
    if len(hs) == 0:
        return []
    if method == "static":
        return records(side, static_estimate(hs, config.smoothing.max_rel_dev, frame)[None],
                       [(start_ns, 0)], source)
    if method == "dynamic":
        t, smooth = dynamic_series(hs, stamps, start_ns, end_ns, config.smoothing, frame)
        return records(side, smooth, nearest_intervals(t, start_ns), source)
    if method == "online":
        return _online(est, source, config, frame)
    raise I24Error(f"--method {method!r}: not one of {', '.join(METHODS)}")


def _online(est: SideEstimates, source: HomographySource, config: ReestimationConfig,
            frame: LocalFrame) -> list[HomographyRecord]:
    """Causal: when an instant becomes available (its background's end) the smoother predicts
    the homography for each ``step_s`` bin until the next background is due."""
    smoother = OnlineSmoother(config.smoothing, frame)
    horizon = config.online_background.step_ns
    hs: list[np.ndarray] = []
    froms: list[int] = []
    for e, avail in zip(est.instants, est.available_ns, strict=True):
        smoother.add(e.stamp_ns / _NS, e.h)
        while froms and froms[-1] >= avail:  # the new instant replaces later bins
            froms.pop()
            hs.pop()
        for t, h in smoother.predict(avail, horizon):
            hs.append(h)
            froms.append(t)
    if not hs:
        return []
    untils = froms[1:] + [0]
    return records(est.side, np.array(hs).reshape(-1, 3, 3),
                   list(zip(froms, untils, strict=True)), source)


def reestimate(bag: str | Path, calibration: Calibration, methods: Sequence[str],
               config: ReestimationConfig | None = None, progress: bool = True,
               sides: Sequence[str] | None = None
               ) -> tuple[dict[str, list[HomographyRecord]], dict[str, SideEstimates]]:
    """Records per method, and each side's instants (of the last background configuration
    used), for the cameras of ``bag``.  ``online`` runs on ``config.online_background``."""
    config = config or ReestimationConfig()
    bad = [m for m in methods if m not in METHODS]
    if bad:
        raise I24Error(f"--method {bad[0]!r}: not one of {', '.join(METHODS)}")
    names = sorted(sides) if sides else sorted(n for n, s in calibration.sides.items() if s.valid)
    unknown = [n for n in names if n not in calibration.sides]
    if unknown:
        raise I24Error(f"camera-side {unknown[0]} is not in the calibration")
    offline = [m for m in methods if m != "online"]
    passes = [(config.background, offline)] if offline or not methods else []
    if "online" in methods:
        passes.append((config.online_background, ["online"]))
    out: dict[str, list[HomographyRecord]] = {m: [] for m in methods}
    per_side: dict[str, SideEstimates] = {}
    for bg_config, group in passes:
        per_side = estimate_sides(bag, calibration, names, bg_config, config, progress)
        for name, est in per_side.items():
            for m in group:
                out[m].extend(series_for(m, est, *est.span_ns, config))
    return out, per_side


def estimate_sides(bag: str | Path, calibration: Calibration, names: Sequence[str],
                   bg_config: BackgroundConfig, config: ReestimationConfig, progress: bool
                   ) -> dict[str, SideEstimates]:
    """Each named side's instants from the bag's backgrounds made with ``bg_config``."""
    cams = sorted({calibration.sides[n].camera_id for n in names})
    bgs = backgrounds_from_bag(bag, cams, bg_config, progress)
    per_side: dict[str, SideEstimates] = {}
    for name in tqdm(names, desc="camera-sides", unit="side", disable=not progress):
        side = calibration.sides[name]
        b = bgs.get(side.camera_id, [])
        if not b:
            raise I24Error(f"{bag}: no frames of camera {side.camera_id}")
        per_side[name] = estimate_side(side, b, config)
    return per_side
