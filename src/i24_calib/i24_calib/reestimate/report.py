"""Full Drift of homography series against the simulator's true cameras, over time, per
camera-side and method, with the seed's figures (Fig. 5 / 11: error over time per camera;
Fig. 12: mean error per camera and method)."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from i24_calib.calibration import Calibration, CameraSide
from i24_calib.homography_store import HomographyStore
from i24_calib.reestimate.metrics import TrueCameras, full_drift, region_points, subdrift_ii
from i24_calib.reestimate.rediscover import InstantEstimate
from i24_msgs_py.arrays import HomographyRecord
from i24_msgs_py.errors import I24Error

__all__ = ["DriftCurve", "drift_curves", "plot_drift", "subdrifts", "summarize", "write_report"]


@dataclass(frozen=True, eq=False)
class DriftCurve:
    """Full Drift of one method on one side.  t_s: (T,) s from the first frame; ft, px: (T,)."""

    t_s: np.ndarray
    ft: np.ndarray
    px: np.ndarray


def _record(store: HomographyStore, side: CameraSide, stamp_ns: int) -> HomographyRecord:
    """The record in force for ``side`` at ``stamp_ns`` (a series being scored has one)."""
    rec = store.lookup(side.camera_id, side.direction, stamp_ns).record
    if rec is None:
        raise I24Error(f"side {side.name}: no homography in force at {stamp_ns} ns")
    return rec


def drift_curves(series: Mapping[str, Sequence[HomographyRecord]], calibration: Calibration,
                 truth: TrueCameras, every_s: float = 1.0, sides: Sequence[str] | None = None
                 ) -> dict[str, dict[str, DriftCurve]]:
    """``{method: {side: curve}}``: at every ``every_s`` of the truth, the record the homography
    service would answer (the method's, else the reference) against the true P."""
    names = sides or [n for n, s in sorted(calibration.sides.items())
                      if s.valid and s.camera_id in truth.camera_ids]
    stamps = truth.stamps_ns
    dt = (stamps[1] - stamps[0]) / 1e9 if len(stamps) > 1 else 1.0
    frames = np.arange(0, len(stamps), max(1, int(round(every_s / dt))))
    out: dict[str, dict[str, DriftCurve]] = {}
    for method, recs in series.items():
        store = HomographyStore.with_reference(calibration, recs)
        out[method] = {}
        for name in names:
            side = calibration.sides[name]
            region = region_points(side, calibration.roadway)
            ft, px = [], []
            for k in frames:
                rec = _record(store, side, int(stamps[k]))
                d = full_drift(rec.h, truth.at(side.camera_id, int(k)), region)
                ft.append(d.ft)
                px.append(d.px)
            out[method][name] = DriftCurve((stamps[frames] - stamps[0]) / 1e9, np.array(ft),
                                           np.array(px))
    return out


def subdrifts(series: Mapping[str, Sequence[HomographyRecord]], calibration: Calibration,
              instants: Mapping[str, Sequence[InstantEstimate]]) -> dict[str, float]:
    """Mean SubDrift (ft) per method at the instants, against each instant's re-estimate on
    its rediscovered points -- for ``reference`` that is SubDrift I (the observed drift),
    for the others SubDrift II.  Needs no truth."""
    out = {}
    for method, recs in series.items():
        store = HomographyStore.with_reference(calibration, recs)
        values = []
        for name, insts in instants.items():
            side = calibration.sides[name]
            for e in insts:
                rec = _record(store, side, e.stamp_ns)
                values.append(subdrift_ii(rec.h, e.h, e.image_pts, e.state_pts).ft)
        out[method] = float(np.mean(values)) if values else float("nan")
    return out


def summarize(curves: Mapping[str, Mapping[str, DriftCurve]], ref_over_ft: float = 3.0
              ) -> dict[str, dict]:
    """Per method: mean Full Drift (ft, px) over sides and time, per side, and the mean over
    the times where the reference's drift exceeds ``ref_over_ft``."""
    ref = curves.get("reference")
    out = {}
    for method, per_side in curves.items():
        ft = np.concatenate([c.ft for c in per_side.values()])
        px = np.concatenate([c.px for c in per_side.values()])
        row = {"mean_ft": float(ft.mean()), "mean_px": float(px.mean()),
               "p95_ft": float(np.percentile(ft, 95)),
               "per_side_ft": {s: float(c.ft.mean()) for s, c in per_side.items()}}
        if ref is not None:
            over = np.concatenate([ref[s].ft > ref_over_ft for s in per_side])
            row[f"mean_ft_where_reference_over_{ref_over_ft:g}ft"] = (
                float(ft[over].mean()) if over.any() else float("nan"))
        out[method] = row
    return out


def plot_drift(curves: Mapping[str, Mapping[str, DriftCurve]], out: Path) -> list[Path]:
    """Two PNGs: Full Drift over time per side (one panel each), and mean per side and method."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    methods = list(curves)
    sides = sorted(next(iter(curves.values())))
    out.mkdir(parents=True, exist_ok=True)
    cols = min(4, len(sides))
    rows = -(-len(sides) // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4 * cols, 2.8 * rows), sharex=True,
                             squeeze=False)
    for ax, side in zip(axes.ravel(), sides, strict=False):
        for m in methods:
            c = curves[m][side]
            ax.plot(c.t_s / 60, c.ft, label=m, lw=1)
        ax.set_title(side, fontsize=9)
        ax.set_ylabel("Full Drift (ft)")
        ax.set_xlabel("time (min)")
    for ax in axes.ravel()[len(sides):]:
        ax.axis("off")
    axes[0, 0].legend(fontsize=7)
    fig.tight_layout()
    over_time = out / "drift_over_time.png"
    fig.savefig(over_time, dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(max(6, len(sides) * 0.9), 3.5))
    width = 0.8 / len(methods)
    for i, m in enumerate(methods):
        ax.bar(np.arange(len(sides)) + i * width, [curves[m][s].ft.mean() for s in sides],
               width, label=m)
    ax.set_xticks(np.arange(len(sides)) + 0.4 - width / 2, sides, rotation=45, ha="right",
                  fontsize=8)
    ax.set_ylabel("mean Full Drift (ft)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    per_side = out / "drift_per_side.png"
    fig.savefig(per_side, dpi=110)
    plt.close(fig)
    return [over_time, per_side]


def write_report(curves: Mapping[str, Mapping[str, DriftCurve]], out: Path) -> dict:
    """``summary.json``, ``summary.md`` and the plots in ``out``; returns the summary."""
    summary = summarize(curves)
    out.mkdir(parents=True, exist_ok=True)
    (out / "summary.json").write_text(json.dumps(summary, indent=1))
    key = next((k for k in next(iter(summary.values())) if k.startswith("mean_ft_where")), None)
    lines = ["| method | mean Full Drift (ft) | p95 (ft) | mean (px) |"
             + (" where ref > 3 ft (ft) |" if key else ""),
             "|---|---|---|---|" + ("---|" if key else "")]
    for m, row in summary.items():
        lines.append(f"| {m} | {row['mean_ft']:.2f} | {row['p95_ft']:.2f} | "
                     f"{row['mean_px']:.2f} |" + (f" {row[key]:.2f} |" if key else ""))
    (out / "summary.md").write_text("\n".join(lines) + "\n")
    plot_drift(curves, out)
    return summary
