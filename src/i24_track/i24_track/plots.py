"""Figures of a track evaluation (matplotlib PNG): time-space diagrams per direction, tracks
coloured by id over the truth (seed Fig. 15/16), and per-vehicle errors (seed Fig. 13)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from i24_msgs_py.arrays import TracksArray
from i24_track.why import CAUSES, SwitchEvents

__all__ = ["error_plot", "time_space_plot", "why_plot"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _points(frames: Sequence[TracksArray], direction: int, t0: int) -> np.ndarray:
    parts = [np.column_stack([np.full(int((f.direction == direction).sum()),
                                      (f.stamp_ns - t0) / 1e9),
                              f.x[f.direction == direction],
                              f.ids[f.direction == direction].astype(np.float64)])
             for f in frames]
    return np.concatenate(parts) if parts else np.zeros((0, 3))


def time_space_plot(truth: Sequence[TracksArray], tracks: Sequence[TracksArray],
                    x_range: tuple[float, float], path: str | Path, title: str = "") -> None:
    """x vs t per direction: truth in grey, tracks coloured by id."""
    plt = _pyplot()
    t0 = truth[0].stamp_ns if truth else 0
    fig, axes = plt.subplots(1, 2, figsize=(15, 5.5), sharey=True)
    for ax, d, name in ((axes[0], 1, "EB"), (axes[1], -1, "WB")):
        gt = _points(truth, d, t0)
        tr = _points(tracks, d, t0)
        ax.scatter(gt[:, 0], gt[:, 1], s=3, c="0.8", label="truth", rasterized=True)
        colours = (tr[:, 2] * 0.618034) % 1.0
        ax.scatter(tr[:, 0], tr[:, 1], s=0.6, c=colours, cmap="tab20", label="tracks",
                   rasterized=True)
        ax.axhspan(x_range[0], x_range[1], color="tab:green", alpha=0.04)
        ax.set_title(f"{title} {name}".strip())
        ax.set_xlabel("time (s)")
    axes[0].set_ylabel("roadway x (ft)")
    axes[0].legend(loc="upper left", markerscale=6)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def error_plot(per_vehicle: dict[int, np.ndarray], path: str | Path, title: str = "") -> None:
    """Per matched truth vehicle: x, y and speed error over time, and their histograms."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(15, 7))
    labels = ("x error (ft)", "y error (ft)", "speed error (ft/s)")
    for rows in list(per_vehicle.values())[:200]:
        for k in range(3):
            axes[0, k].plot(rows[:, 0], rows[:, k + 1], lw=0.5, alpha=0.5)
    data = np.concatenate(list(per_vehicle.values())) if per_vehicle else np.zeros((0, 4))
    for k in range(3):
        axes[0, k].set_ylabel(labels[k])
        axes[0, k].set_xlabel("time (s)")
        axes[1, k].hist(data[:, k + 1], bins=80, color="tab:blue")
        axes[1, k].set_xlabel(labels[k])
    fig.suptitle(title or "errors of matched track-truth pairs (IoU >= 0.1)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def why_plot(events: SwitchEvents, x_range: tuple[float, float], path: str | Path,
             title: str = "") -> None:
    """ID switches and fragmentations by cause: counts, and where along x (stacked)."""
    plt = _pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(16, 4.5), width_ratios=(1, 2, 2))
    colors = dict(zip(CAUSES, ("tab:red", "tab:orange", "tab:blue", "tab:purple",
                                "tab:gray"), strict=True))
    kinds = (("switch", events.switch), ("fragment", events.fragment))
    width = 0.4
    for k, (kind, _) in enumerate(kinds):
        counts = events.counts(kind)
        axes[0].bar(np.arange(len(CAUSES)) + (k - 0.5) * width, list(counts.values()), width,
                    label=kind, color=("tab:red", "tab:blue")[k], alpha=0.8)
    axes[0].set_xticks(np.arange(len(CAUSES)), CAUSES, rotation=30)
    axes[0].set_ylabel("events")
    axes[0].legend()
    bins = np.linspace(x_range[0], x_range[1], 61)
    for ax, (kind, sel) in zip(axes[1:], kinds, strict=True):
        xs = [events.x[sel & (events.cause == c)] for c in CAUSES]
        ax.hist(xs, bins=bins, stacked=True, label=list(CAUSES),
                color=[colors[c] for c in CAUSES])
        ax.set_xlabel("roadway x (ft)")
        ax.set_ylabel(f"{kind}es" if kind == "switch" else f"{kind}s")
        ax.legend(fontsize=8)
    fig.suptitle(title or "why identities break (i24-eval --why)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
