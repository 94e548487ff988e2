"""The release's homographies (``hg/{reference,static,dynamic}``) -> the project's calibration
and a homography series the homography server and ``i24-track --homographies`` load.

* reference: the calibration (``Calibration``, own format), with the roadway system of a
  calibration the user names (the release's coordinate library is a pickle of the authors'
  classes; the I-24 MOTION calibration folder holds the same median spline);
* static: one open-ended ``STATIC`` record per side;
* dynamic: ``N x 3 x 3`` / ``N x 3 x 4``, one matrix every 10 s; the matrix for time t is
  index ``round(t / 10)``, so record i is valid over [10 i - 5, 10 i + 5) s;
* NaN matrices: an undefined side, imported as invalid (reported by name, never used).

Pixels: the authors' library holds 4K (3840 x 2160) matrices and takes 1080p video pixels
with ``downsample=2``; the files themselves do not say which they are.  :func:`resolution`
decides from where the sides' roadway fields of view project: inside a 1080p frame, or
about twice as far.  Every side is imported in video (1080p) pixels.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from i24_calib.calibration import Calibration, CameraSide
from i24_i24v.layout import Release, parse_side_file, side_file
from i24_msgs_py.arrays import Direction, HomographyRecord, HomographySource
from i24_msgs_py.errors import I24Error

__all__ = ["DYNAMIC_STEP_S", "HgSet", "HomographyImport", "field_of_view_reach",
           "import_homographies", "read_hg_folder", "resolution"]

DYNAMIC_STEP_S = 10.0
VIDEO_SIZE = (1920, 1080)
_NS = 1_000_000_000
#: a side's field of view projecting this far beyond the 1080p frame is a 4K matrix
_BEYOND = 1.25
_SHAPES = {"H": (3, 3), "P": (3, 4)}


@dataclass(frozen=True)
class HgSet:
    """One ``hg/<kind>`` folder: ``{(camera, direction): (H, P)}``, H (3, 3) or (N, 3, 3),
    P (3, 4) or (N, 3, 4); and the files that could not be used, with why."""

    kind: str
    sides: dict[tuple[str, int], tuple[np.ndarray, np.ndarray]]
    problems: tuple[str, ...] = ()


def _load_matrix(path: Path, kind: str, dynamic: bool) -> np.ndarray:
    try:
        arr = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise I24Error(f"{path}: not a numpy array file ({exc})") from None
    want = _SHAPES[kind]
    ok = arr.shape[1:] == want and arr.ndim == 3 if dynamic else arr.shape == want
    if not ok:
        shape = f"N x {want[0]} x {want[1]}" if dynamic else f"{want[0]} x {want[1]}"
        raise I24Error(f"{path}: shape {arr.shape} is not {shape}")
    return arr.astype(np.float64)


def read_hg_folder(folder: Path, kind: str) -> HgSet:
    """Every H / P pair of one folder; a side with only one of the two, a bad name or shape
    is a problem (named), not an abort."""
    if not folder.is_dir():
        raise I24Error(f"{folder}: no such homography folder")
    found: dict[tuple[str, int], dict[str, np.ndarray]] = {}
    problems = []
    for path in sorted(folder.glob("*.npy")):
        try:
            matrix, camera, direction = parse_side_file(path)
            found.setdefault((camera, direction), {})[matrix] = _load_matrix(
                path, matrix, kind == "dynamic")
        except I24Error as exc:
            problems.append(str(exc))
    sides = {}
    for key, pair in sorted(found.items()):
        if set(pair) != {"H", "P"}:
            missing = "P" if "H" in pair else "H"
            problems.append(f"{folder / side_file(missing, *key)}: missing (side skipped)")
        elif kind == "dynamic" and len(pair["H"]) != len(pair["P"]):
            problems.append(f"{folder}: {key[0]} {'EB' if key[1] > 0 else 'WB'}: "
                            f"{len(pair['H'])} H but {len(pair['P'])} P matrices")
        else:
            sides[key] = (pair["H"], pair["P"])
    return HgSet(kind, sides, tuple(problems))


def field_of_view_reach(p: np.ndarray, calibration: Calibration, camera_id: str,
                        direction: int) -> float | None:
    """How far the side's field of view (its roadway extent in ``calibration``) reaches in
    the image through ``p`` (3, 4): the 90th percentile of its projected u / 1920 and
    v / 1080, the larger.  About 0.85 for 1080p matrices and 1.7 for 4K ones on the real
    I-24 calibration; None without an extent, a finite P or points in front of the camera."""
    side = calibration.sides.get(f"{camera_id}_{'EB' if direction > 0 else 'WB'}")
    if side is None or side.extent is None or not np.isfinite(p).all():
        return None
    x0, x1, y0, y1 = side.extent
    gx, gy = np.meshgrid(np.linspace(x0, x1, 9), np.linspace(y0, y1, 5))
    state, _ = calibration.roadway.roadway_to_state(gx.ravel(), gy.ravel())
    homog = np.column_stack([state, np.zeros(len(state)), np.ones(len(state))]) @ p.T
    ok = np.isfinite(homog).all(axis=1) & (homog[:, 2] > 0)
    if ok.sum() < 5:
        return None
    uv = homog[ok, :2] / homog[ok, 2:]
    return float((np.percentile(uv, 90, axis=0) / np.array(VIDEO_SIZE)).max())


def resolution(reaches: list[float]) -> str:
    """``"4K"`` or ``"1080p"`` for a release from its sides' :func:`field_of_view_reach`: one
    side's extent may cover only part of its view, so the median decides (one release, one
    pixel scale); no side with an extent: 4K, the authors' library's default."""
    if not reaches:
        return "4K"
    return "4K" if float(np.median(reaches)) > _BEYOND else "1080p"


@dataclass
class HomographyImport:
    """What :func:`import_homographies` made: the calibration, the series records, the
    pixels the release's matrices were in (and each side's field-of-view reach), the
    undefined sides and the problems."""

    calibration: Calibration
    records: list[HomographyRecord]
    found: str = "4K"
    reach: dict[str, float] = field(default_factory=dict)
    undefined: list[str] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)


def _to_video(h: np.ndarray, p: np.ndarray, res: str) -> tuple[np.ndarray, np.ndarray]:
    """(H, P) in 1080p video pixels (4K matrices: the pixel scale halved)."""
    if res != "4K":
        return h, p
    s = np.diag([0.5, 0.5, 1.0])
    return h @ np.linalg.inv(s), s @ p


def _dynamic_interval(i: int, origin_ns: int) -> tuple[int, int]:
    half = int(DYNAMIC_STEP_S * _NS) // 2
    centre = origin_ns + i * int(DYNAMIC_STEP_S * _NS)
    return max(0, centre - half), centre + half


def import_homographies(release: Release, roadway: Calibration, origin_ns: int = 0
                        ) -> HomographyImport:
    """Read ``hg/reference`` (required), ``hg/static`` and ``hg/dynamic`` (if present)."""
    ref = read_hg_folder(release.hg("reference"), "reference")
    reach = {f"{cam}_{'EB' if d > 0 else 'WB'}": r for (cam, d), (_, p) in ref.sides.items()
             if (r := field_of_view_reach(p, roadway, cam, d)) is not None}
    found = resolution(list(reach.values()))
    sides, undefined = {}, []
    for (cam, d), (h, p) in ref.sides.items():
        name = f"{cam}_{'EB' if d > 0 else 'WB'}"
        h, p = _to_video(h, p, found)
        base = roadway.sides.get(name)
        side = CameraSide(cam, d, h, p, base.extent if base else None)
        if not side.valid:
            undefined.append(name)
        sides[name] = side
    out = HomographyImport(Calibration(roadway.roadway, sides, roadway.class_sizes), [],
                           found, reach, undefined, list(ref.problems))
    for kind, source in (("static", HomographySource.STATIC),
                         ("dynamic", HomographySource.DYNAMIC)):
        if release.hg(kind).is_dir():
            out.records += _series(read_hg_folder(release.hg(kind), kind), source, found,
                                   origin_ns, out.problems)
    return out


def _series(hg: HgSet, source: HomographySource, found: str, origin_ns: int,
            problems: list[str]) -> list[HomographyRecord]:
    problems += hg.problems
    records = []
    for (cam, d), (hs, ps) in hg.sides.items():
        hs, ps = hs.reshape(-1, 3, 3), ps.reshape(-1, 3, 4)
        for i, (h, p) in enumerate(zip(hs, ps, strict=True)):
            h, p = _to_video(h, p, found)
            a, b = ((0, 0) if source == HomographySource.STATIC
                    else _dynamic_interval(i, origin_ns))
            valid = bool(np.isfinite(h).all() and np.isfinite(p).all())
            records.append(HomographyRecord(cam, Direction(d), h, p, a, b, source, valid))
    return records
