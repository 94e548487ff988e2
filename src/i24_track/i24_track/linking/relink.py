"""The linking stage on a tracker's output: tracklets -> links -> trajectories, smoothed.

Each chain of linked tracklets becomes one trajectory with the first tracklet's id.  Its
rows are its tracklets' rows plus one row per output stamp inside every gap a link bridged
(status ``LOST``); where linked tracklets overlap, the rows of one stamp are averaged.  Then
every trajectory is smoothed by the trackers' own Kalman model
(:func:`~i24_track.linking.smoother.rts_smooth`, the tracker's measured states as its
measurements), so a gap is filled with the model's interpolation; without smoothing, gaps
are interpolated linearly and the other rows kept as they are.  A trajectory's class is the
one most of its measured states have.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from i24_msgs_py.arrays import TracksArray, TrackStatus
from i24_track.iou import expand_ranges
from i24_track.kalman import KalmanParams
from i24_track.linking.linker import LinkConfig, Links, chain_roots, link_tracklets
from i24_track.linking.smoother import rts_smooth
from i24_track.linking.tracklets import Tracklets, majority_class, table_starts
from i24_track.state_table import STATE_COLUMNS, frames_from_table, states_by_track

__all__ = ["LinkResult", "link_frames", "link_table"]

_STATE = ("x", "y", "length", "width", "height", "speed")
#: Rows smoothed at once (whole trajectories; the smoother's work arrays are ~400 bytes a
#: row, so an hour's 30 M rows go in batches).
SMOOTH_BATCH_ROWS = 2_000_000


@dataclass(frozen=True)
class LinkResult:
    """What :func:`link_table` made.

    Attributes:
        table: the linked tracks table (columns of ``STATE_COLUMNS`` and ``stamp_ns``,
            sorted by (id, stamp)).
        links: the links chosen.  tracklets: how many tracklets went in.
        trajectories: how many trajectories came out.  dropped: trajectories dropped for
            ``min_measured``.  seconds: time spent finding the ``tracklets``' ends, the
            ``links``, rebuilding the ``rows`` and smoothing (``smooth``).
    """

    table: dict[str, np.ndarray]
    links: Links
    tracklets: int
    trajectories: int
    dropped: int
    seconds: dict[str, float]


def link_table(table: Mapping[str, np.ndarray], grid_ns: np.ndarray,
               config: LinkConfig | None = None, params: KalmanParams | None = None,
               smooth: bool = True, progress: bool = False, link: bool = True
               ) -> LinkResult:
    """Link a tracks table's tracklets and rebuild it.

    Args:
        table: a tracks table sorted by (id, stamp) (:func:`states_by_track`).
        grid_ns: (S,) int64 the output stamps (a gap is filled at those inside it).
        config: the link costs.  params: the smoother's model (default: the trackers').
        smooth: RTS-smooth every trajectory (else: interpolate the gaps linearly).
        progress: a progress bar over the smoothing batches.
        link: False: no links (each tracklet a trajectory; to smooth a run as it is).
    """
    config = config or LinkConfig()
    clock = [time.perf_counter()]

    def lap() -> float:
        clock.append(time.perf_counter())
        return clock[-1] - clock[-2]

    tracklets = Tracklets.from_table(table)
    seconds = {"tracklets": lap()}
    links = link_tracklets(tracklets, config) if link else Links.empty()
    root = chain_roots(len(tracklets), links)
    seconds["links"] = lap()
    cols = _with_gap_rows(table, tracklets, links, root, np.unique(np.asarray(grid_ns)))
    cols = _merge_equal_stamps(cols)
    starts = table_starts(cols["chain"])
    measured = cols["status"] == TrackStatus.CONFIRMED
    chain_measured = np.add.reduceat(measured.astype(np.int64), starts[:-1]) \
        if len(measured) else np.zeros(0, np.int64)
    state = np.column_stack([cols[k] for k in _STATE]) if len(measured) else np.zeros((0, 6))
    seconds["rows"] = lap()
    if smooth:
        state = _smooth_in_batches(cols["stamp_ns"], state, measured, starts, params,
                                   progress)
    else:
        state = _interpolate_gaps(cols["stamp_ns"], state, cols["gap"])
    seconds["smooth"] = lap()
    for k, name in enumerate(_STATE):
        cols[name] = state[:, k]
    owner = np.repeat(np.arange(len(starts) - 1), np.diff(starts))
    # a chain's class: the one most of its measured rows have (else of all its rows)
    cols["classes"] = majority_class(cols["classes"], owner, len(starts) - 1,
                                     measured + 1e-6)[owner].astype(
        np.asarray(table["classes"]).dtype)
    keep_chain = chain_measured >= config.min_measured
    keep = slice(None) if keep_chain.all() else keep_chain[owner]
    result = {k: np.asarray(cols[k])[keep] for k in (*STATE_COLUMNS, "stamp_ns")}
    result["ids"] = tracklets.ids[cols["chain"]][keep]
    seconds["rows"] += lap()
    return LinkResult(result, links, len(tracklets), int(keep_chain.sum()),
                      int((~keep_chain).sum()), seconds)


def _smooth_in_batches(stamps: np.ndarray, state: np.ndarray, measured: np.ndarray,
                       starts: np.ndarray, params: KalmanParams | None,
                       progress: bool = False) -> np.ndarray:
    """(N, 6) smoothed states, trajectories taken whole in batches of about
    ``SMOOTH_BATCH_ROWS`` rows, of similar lengths (the smoother loops over the longest
    trajectory of a batch, so the long ones go together)."""
    out = np.empty_like(state)
    lengths = np.diff(starts)
    order = np.argsort(-lengths, kind="stable")
    cut = np.searchsorted(np.cumsum(lengths[order]),
                          np.arange(SMOOTH_BATCH_ROWS, starts[-1], SMOOTH_BATCH_ROWS))
    batches = np.split(order, np.unique(cut + 1))
    for batch in tqdm(batches, desc="smoothing", unit="batch", disable=not progress):
        if not len(batch):
            continue
        _, rows = expand_ranges(starts[batch], lengths[batch])
        sub = np.r_[0, np.cumsum(lengths[batch])]
        out[rows] = rts_smooth(stamps[rows], state[rows, :5], measured[rows], sub,
                               state[starts[batch], 5], params).x
    return out


def _with_gap_rows(table: Mapping[str, np.ndarray], tracklets: Tracklets, links: Links,
                   root: np.ndarray, grid: np.ndarray) -> dict[str, np.ndarray]:
    """The table's rows keyed by chain (``chain``: its root tracklet) plus a ``LOST`` row at
    every grid stamp strictly inside each bridged gap (``gap``: True there), sorted by
    (chain, stamp)."""
    owner = np.repeat(np.arange(len(tracklets)), np.diff(tracklets.starts))
    cols = {k: np.asarray(table[k]) for k in (*STATE_COLUMNS, "stamp_ns")}
    cols["chain"] = root[owner]
    cols["gap"] = np.zeros(len(owner), bool)
    end_ns = np.asarray(table["stamp_ns"])[tracklets.starts[1:] - 1][links.before] \
        if len(links) else np.zeros(0, np.int64)
    start_ns = np.asarray(table["stamp_ns"])[tracklets.starts[:-1]][links.after] \
        if len(links) else np.zeros(0, np.int64)
    lo = np.searchsorted(grid, end_ns, side="right")
    hi = np.maximum(np.searchsorted(grid, start_ns, side="left"), lo)
    link, at = expand_ranges(lo, hi - lo)
    last_row = tracklets.starts[1:][links.before] - 1 if len(links) else np.zeros(0, np.int64)
    gap = {k: v[last_row[link]] for k, v in cols.items()}   # carries id, direction, ...
    gap["stamp_ns"] = grid[at].astype(np.int64)
    gap["status"] = np.full(len(link), TrackStatus.LOST, np.asarray(cols["status"]).dtype)
    gap["gap"] = np.ones(len(link), bool)
    both = {k: np.concatenate([cols[k], gap[k]]) for k in cols}
    order = np.lexsort((both["stamp_ns"], both["chain"]))
    return {k: v[order] for k, v in both.items()}


def _merge_equal_stamps(cols: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """One row per (chain, stamp): overlapping tracklets' rows averaged (the measured ones
    where there are any), ``CONFIRMED`` if any was."""
    n = len(cols["stamp_ns"])
    if n < 2:
        return cols
    new = np.r_[True, (cols["chain"][1:] != cols["chain"][:-1])
                | (cols["stamp_ns"][1:] != cols["stamp_ns"][:-1])]
    if new.all():
        return cols
    group = np.cumsum(new) - 1
    first = np.flatnonzero(new)
    measured = cols["status"] == TrackStatus.CONFIRMED
    any_measured = np.bincount(group, measured, minlength=len(first)) > 0
    weight = np.where(measured | ~any_measured[group], 1.0, 0.0)
    total = np.bincount(group, weight, minlength=len(first))
    out = {k: v[first] for k, v in cols.items()}
    for name in (*_STATE, "confidences"):
        mean = np.bincount(group, weight * np.asarray(cols[name], np.float64),
                           minlength=len(first)) / total
        out[name] = mean.astype(np.asarray(cols[name]).dtype)
    out["status"] = np.where(any_measured, TrackStatus.CONFIRMED,
                             out["status"]).astype(cols["status"].dtype)
    out["gap"] = np.bincount(group, cols["gap"], minlength=len(first)) == total
    return out


def _interpolate_gaps(stamps: np.ndarray, state: np.ndarray, gap: np.ndarray
                      ) -> np.ndarray:
    """Gap rows linearly between the tracklet rows before and after them (a bridged gap
    lies inside its chain, between the rows of the two tracklets it links)."""
    out = state.copy()
    rows = np.flatnonzero(gap)
    if not len(rows):
        return out
    known = np.flatnonzero(~gap)
    pos = np.searchsorted(known, rows)
    before, after = known[pos - 1], known[pos]
    w = (stamps[rows] - stamps[before]) / (stamps[after] - stamps[before])
    out[rows] = state[before] + w[:, None] * (state[after] - state[before])
    return out


def link_frames(frames: Sequence[TracksArray], config: LinkConfig | None = None,
                params: KalmanParams | None = None, smooth: bool = True, link: bool = True
                ) -> tuple[list[TracksArray], LinkResult]:
    """:func:`link_table` on a list of frames (one per stamp); the linked frames on the
    same stamps."""
    grid = np.array([f.stamp_ns for f in frames], np.int64)
    result = link_table(states_by_track(frames), grid, config, params, smooth, link=link)
    return frames_from_table(result.table["stamp_ns"], result.table, at=grid), result
