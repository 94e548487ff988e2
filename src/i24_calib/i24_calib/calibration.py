"""A calibrated camera network: the roadway system plus every camera-side's H and P.

Loads the I-24 MOTION layout (``correspondences.json`` + ``splines.json`` as in
``../shared/data/i24/calibration_P01_P40``) and the project's own format, and answers every
conversion per camera-side.

The project's own format is a folder with two files, never pickle:

* ``calibration.json``: ``{"format": "i24-calibration", "version": 1, "eb_side": +-1,
  "image_scale": s, "class_sizes": {name: [l, w, h]}, "sides": {name: {"camera_id",
  "direction", "h": 3x3, "p": 3x4, "extent": [xmin, xmax, ymin, ymax] | null,
  "image_pts": [[x, y], ...] | null, "state_pts": [[x, y], ...] | null}}}`` (NaN as null)
* ``roadway.npz``: ``points``, ``tangents`` (K, 2), ``ds``, ``u0`` of the median curve and,
  if present, ``gamma_x0``, ``gamma_step``, ``gamma_eb``, ``gamma_wb``.

Camera-side names are parsed strictly: ``P<pole>C<camera>_EB`` or ``_WB`` (two digits each,
upper case), anything else is an error naming the file.  Loading logs a warning listing the
median's ill-conditioned x ranges (:mod:`i24_calib.conditioning`).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from i24_calib import calibration_files as files
from i24_calib.boxes import (
    RoadwayBoxSet,
    image_to_roadway_boxes,
    roadway_to_state_corners,
    state_corners_to_image,
)
from i24_calib.calibration_files import SIDE_NAME, parse_side_name, side_name
from i24_calib.curve import MedianCurve
from i24_calib.roadway import RoadwaySystem
from i24_calib.validity import Invalid
from i24_calib.yellow import YellowLineOffsets
from i24_msgs_py.classes import MEAN_SIZE_FT, NUM_CLASSES, VehicleClass
from i24_msgs_py.errors import CalibrationError, FieldError, I24Error

__all__ = ["SIDE_NAME", "Calibration", "CameraSide", "load_class_sizes", "parse_side_name",
           "side_name"]

FORMAT = "i24-calibration"
#: Boxes converted per block: small enough for the temporaries to stay in cache.
_CHUNK = 8192
_LOG = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class CameraSide:
    """One camera looking at one direction of travel.

    Attributes:
        camera_id: e.g. ``P10C01``.  direction: +1 EB, -1 WB.
        h: (3, 3) image px -> state plane ft.  p: (3, 4) state plane (x, y, z, 1) -> image.
        extent: roadway (xmin, xmax, ymin, ymax) ft of the field of view, if known.
        image_pts, state_pts: (N, 2) correspondences, if known.
    """

    camera_id: str
    direction: int
    h: np.ndarray
    p: np.ndarray
    extent: tuple[float, float, float, float] | None = None
    image_pts: np.ndarray | None = field(default=None, repr=False)
    state_pts: np.ndarray | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        h = np.array(self.h, dtype=np.float64).reshape(3, 3)
        p = np.array(self.p, dtype=np.float64).reshape(3, 4)
        object.__setattr__(self, "h", h)
        object.__setattr__(self, "p", p)
        if self.direction not in (1, -1):
            raise CalibrationError(f"camera-side {self.camera_id}: direction must be +1 or -1")

    @property
    def name(self) -> str:
        return side_name(self.camera_id, self.direction)

    @property
    def valid(self) -> bool:
        """False where the homography is undefined (NaN), as for some I-24 Video sides."""
        return bool(np.isfinite(self.h).all() and np.isfinite(self.p).all())

    def scaled(self, factor: float) -> CameraSide:
        """The same side for images resized by ``factor`` (0.5: 4K -> 1080p)."""
        s = np.diag([factor, factor, 1.0])
        pts = None if self.image_pts is None else self.image_pts * factor
        return replace(self, h=self.h @ np.linalg.inv(s), p=s @ self.p, image_pts=pts)


def load_class_sizes(path: str | Path) -> dict[VehicleClass, tuple[float, float, float]]:
    """Per-class mean (l, w, h) ft from a fitted Kalman parameter file (``class_size``)."""
    path = Path(path)
    sizes = files.entry(files.read_json(path), "class_size", path)
    return files.class_sizes(sizes, path, "class_size")


@dataclass(frozen=True, eq=False)
class Calibration:
    """The roadway system and all camera-sides, with conversions per camera-side.

    Attributes:
        roadway: the roadway coordinate system.
        sides: ``{"P01C01_EB": CameraSide, ...}``.
        class_sizes: per-class mean (l, w, h) ft priors.
        image_scale: factor from the calibration's pixels to the frames' pixels.
    """

    roadway: RoadwaySystem
    sides: dict[str, CameraSide]
    class_sizes: dict[VehicleClass, tuple[float, float, float]] = field(default_factory=dict)
    image_scale: float = 1.0

    # -- lookup -------------------------------------------------------------------------
    def side(self, camera_id: str, direction: int) -> CameraSide:
        """The camera-side, or a clear error naming it."""
        name = side_name(camera_id, direction)
        try:
            return self.sides[name]
        except KeyError:
            raise CalibrationError(f"no camera-side {name} in the calibration "
                                   f"({len(self.sides)} sides)") from None

    @property
    def camera_ids(self) -> list[str]:
        return sorted({s.camera_id for s in self.sides.values()})

    def correspondence_x(self, camera_id: str, direction: int | None = None,
                         valid_only: bool = False) -> np.ndarray:
        """(N,) roadway x (ft) of the state plane correspondences of a camera's sides (of
        one side with ``direction``; of valid sides only with ``valid_only``): where the
        camera looks along the road.  Empty where there are none."""
        pts = [np.asarray(s.state_pts, np.float64).reshape(-1, 2)
               for s in self.sides.values()
               if s.camera_id == camera_id and (direction is None or s.direction == direction)
               and (s.valid or not valid_only) and s.state_pts is not None]
        pts = [p for p in pts if len(p)]
        if not pts:
            return np.zeros(0)
        return np.asarray(self.roadway.state_to_roadway(np.concatenate(pts)).x, np.float64)

    def class_heights(self, classes: np.ndarray) -> np.ndarray:
        """(N,) ft mean height of each box's class (the calibration's sizes, else the
        embedded table); an unknown class id is an error naming it."""
        cls = np.asarray(classes).reshape(-1)
        table = np.array([self.class_sizes.get(VehicleClass(k), MEAN_SIZE_FT[VehicleClass(k)])[2]
                          for k in range(NUM_CLASSES)])
        bad = ~np.isin(cls, np.arange(NUM_CLASSES))
        if bad.any():
            raise FieldError("classes", f"unknown vehicle class id {cls[bad][0].item()!r} "
                             f"(known: 0..{NUM_CLASSES - 1})")
        return table[cls.astype(np.int64)]

    # -- conversions --------------------------------------------------------------------
    def image_to_roadway(self, camera_id: str, direction: int, corners: np.ndarray,
                         classes: np.ndarray | None = None) -> RoadwayBoxSet:
        """Image boxes (N, 8, 2) px of one camera-side -> roadway boxes (NO_HOMOGRAPHY if the
        side's homography is undefined).

        Args:
            classes: (N,) vehicle class ids; where given, a box whose fitted height is <= 0
                takes its class height (counted in ``height_from_class``) instead of being
                DEGENERATE.
        """
        side = self.side(camera_id, direction)
        corners = np.asarray(corners, dtype=np.float64).reshape(-1, 8, 2)
        if not side.valid:
            n = len(corners)
            nan = np.full(n, np.nan)
            return RoadwayBoxSet(nan, nan, nan, nan, nan, np.full(n, direction, np.int8),
                                 np.full(n, Invalid.NO_HOMOGRAPHY, np.uint8))
        heights = None if classes is None else self.class_heights(classes)
        if heights is not None and len(heights) != len(corners):
            raise FieldError("classes", f"{len(heights)} class ids for {len(corners)} boxes")
        blocks = max(1, -(-len(corners) // _CHUNK))
        height_parts = [None] * blocks if heights is None else np.array_split(heights, blocks)
        parts = [image_to_roadway_boxes(chunk, side.h, side.p, self.roadway, hc)
                 for chunk, hc in zip(np.array_split(corners, blocks), height_parts,
                                      strict=True)]
        return parts[0] if len(parts) == 1 else RoadwayBoxSet(
            *(np.concatenate([getattr(r, f.name) for r in parts]) for f in fields(RoadwayBoxSet)))

    def roadway_to_image(self, camera_id: str, direction: int, x: np.ndarray, y: np.ndarray,
                         length: np.ndarray, width: np.ndarray, height: np.ndarray,
                         box_direction: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Roadway boxes -> image corners (N, 8, 2) px in this camera-side, and reasons."""
        side = self.side(camera_id, direction)
        corners, reason = roadway_to_state_corners(x, y, length, width, height, box_direction,
                                                   self.roadway)
        if not side.valid:
            reason = np.full_like(reason, Invalid.NO_HOMOGRAPHY)
        return state_corners_to_image(corners, side.p), reason

    # -- I/O ----------------------------------------------------------------------------
    @classmethod
    def load(cls, path: str | Path, **kwargs: Any) -> Calibration:
        """Load a calibration folder: the project's own format or the I-24 MOTION layout."""
        path = Path(path)
        if (path / "calibration.json").is_file():
            return cls.load_own(path)
        if (path / "correspondences.json").is_file():
            return cls.load_i24(path, **kwargs)
        if not path.exists():
            raise CalibrationError("no such calibration folder", path=path)
        raise CalibrationError("not a calibration folder (no calibration.json or "
                               "correspondences.json)", path=path)

    @classmethod
    def load_i24(cls, path: str | Path, *, ds: float = 1.0,
                 yellow_dir: str | Path | None = None,
                 kalman_params: str | Path | None = None) -> Calibration:
        """Load ``correspondences.json`` + ``splines.json`` (I-24 MOTION layout, 4K pixels).

        Args:
            yellow_dir: folder with ``ae_cache_{EB,WB}.csv`` yellow-line points for the gamma
                table (default: ``../aerial_yellow_line_points`` beside ``path`` if present;
                ``False``-like ``""`` for none).
            kalman_params: fitted Kalman parameter JSON for the class sizes (default:
                ``../kalman_filter_params/kf_params_save4.json`` if present).
        """
        path = Path(path)
        corr_path, splines_path = path / "correspondences.json", path / "splines.json"
        corr = files.read_json(corr_path)
        m = files.entry(files.read_json(splines_path), "median_tck", splines_path)
        try:
            tck = (np.array(files.entry(m, "t", splines_path, "median_tck"), dtype=float),
                   [np.array(c, dtype=float) for c in files.entry(m, "c", splines_path,
                                                                  "median_tck")],
                   int(files.entry(m, "k", splines_path, "median_tck")))
            curve = MedianCurve.from_tck(tck, float(tck[0][0]), float(tck[0][-1]), ds=ds)
        except (TypeError, ValueError, IndexError) as exc:
            if isinstance(exc, I24Error):
                raise
            raise CalibrationError(f"not a valid spline ({exc})", path=splines_path,
                                   key="median_tck") from None
        extents = files.read_extents(path / "camera_extents.config")
        sides = {}
        for name, e in corr.items():
            camera_id, direction = parse_side_name(name, str(corr_path))

            def get(key: str, name: str = name, e: Any = e) -> Any:
                return files.entry(e, key, corr_path, name)

            sides[name] = CameraSide(
                camera_id, direction, files.matrix(get("H"), 3, 3, corr_path, f"{name}.H"),
                files.matrix(get("P"), 3, 4, corr_path, f"{name}.P"), extents.get(name),
                files.points(get("corr_pts_px"), corr_path, f"{name}.corr_pts_px", flat=True),
                files.points(get("space_pts_ft"), corr_path, f"{name}.space_pts_ft",
                             flat=True))
        eb_side = _eb_side_from_points(curve, sides)
        yellow = None
        ydir = Path(yellow_dir) if yellow_dir else path.parent / "aerial_yellow_line_points"
        if yellow_dir != "" and (ydir / "ae_cache_EB.csv").is_file():
            yellow = _gamma_from_aerial(curve, ydir)
        kp = Path(kalman_params) if kalman_params else (
            path.parent / "kalman_filter_params" / "kf_params_save4.json")
        sizes = load_class_sizes(kp) if kp.is_file() else {}
        return _reported(cls(RoadwaySystem(curve, eb_side, yellow), sides, sizes), path)

    def save(self, path: str | Path) -> None:
        """Write the project's own format (``calibration.json`` + ``roadway.npz``)."""
        path = Path(path)
        path.mkdir(parents=True, exist_ok=True)
        doc = {
            "format": FORMAT, "version": 1, "eb_side": self.roadway.eb_side,
            "image_scale": self.image_scale,
            "class_sizes": {c.label: list(v) for c, v in self.class_sizes.items()},
            "sides": {n: {"camera_id": s.camera_id, "direction": s.direction,
                          "h": files.nan_list(s.h), "p": files.nan_list(s.p),
                          "extent": list(s.extent) if s.extent else None,
                          "image_pts": None if s.image_pts is None else s.image_pts.tolist(),
                          "state_pts": None if s.state_pts is None else s.state_pts.tolist()}
                      for n, s in self.sides.items()},
        }
        (path / "calibration.json").write_text(json.dumps(doc, indent=1))
        curve, yellow = self.roadway.curve, self.roadway.yellow
        arrays: dict[str, Any] = {"points": curve.points, "tangents": curve.tangents,
                                  "ds": curve.ds, "u0": curve.u0}
        if yellow is not None:
            arrays |= {"gamma_x0": yellow.x0, "gamma_step": yellow.step,
                       "gamma_eb": yellow.gamma_eb, "gamma_wb": yellow.gamma_wb}
        np.savez_compressed(path / "roadway.npz", **arrays)

    @classmethod
    def load_own(cls, path: str | Path) -> Calibration:
        """Read the project's own format (see the module docstring)."""
        path = Path(path)
        where = path / "calibration.json"
        doc = files.read_json(where)
        if doc.get("format") != FORMAT:
            raise CalibrationError(f"is {doc.get('format')!r}, not {FORMAT!r}", path=where,
                                   key="format")
        curve, yellow = files.read_roadway(path / "roadway.npz")
        sides_doc = doc.get("sides", {})
        if not isinstance(sides_doc, dict):
            raise CalibrationError(f"expected an object, got {type(sides_doc).__name__}",
                                   path=where, key="sides")
        sides = {name: _own_side(name, s, where) for name, s in sides_doc.items()}
        sizes = files.class_sizes(doc.get("class_sizes", {}), where, "class_sizes")
        eb_side = files.number(files.entry(doc, "eb_side", where), where, "eb_side")
        scale = files.number(doc.get("image_scale", 1.0), where, "image_scale")
        try:
            system = RoadwaySystem(curve, int(eb_side), yellow)
        except CalibrationError as exc:
            raise CalibrationError(str(exc), path=where, key="eb_side") from None
        return _reported(cls(system, sides, sizes, scale), path)


def _own_side(name: str, s: Any, where: Path) -> CameraSide:
    """One entry of ``calibration.json``'s ``sides``; its key must name its camera and
    direction."""
    camera_id, direction = parse_side_name(name, str(where))
    key = f"sides.{name}"

    def get(field: str) -> Any:
        return files.entry(s, field, where, key)

    if get("camera_id") != camera_id or get("direction") != direction:
        raise CalibrationError(f"camera_id {s['camera_id']!r} and direction "
                               f"{s['direction']!r} do not match its name", path=where,
                               key=key)
    extent = None
    if s.get("extent"):
        ext = files.points(s["extent"], where, f"{key}.extent", flat=True)
        if ext.shape != (2, 2):
            raise CalibrationError(f"expected [xmin, xmax, ymin, ymax], got {s['extent']!r}",
                                   path=where, key=f"{key}.extent")
        extent = (float(ext[0, 0]), float(ext[0, 1]), float(ext[1, 0]), float(ext[1, 1]))
    pts = [None if s.get(k) is None else files.points(s[k], where, f"{key}.{k}", flat=True)
           for k in ("image_pts", "state_pts")]
    return CameraSide(camera_id, direction, files.matrix(get("h"), 3, 3, where, f"{key}.h"),
                      files.matrix(get("p"), 3, 4, where, f"{key}.p"), extent, *pts)


def _reported(cal: Calibration, path: Path) -> Calibration:
    """Log the median's ill-conditioned ranges (the load-time report); the calibration."""
    lines = cal.roadway.curve.conditioning.report()
    if lines:
        _LOG.warning("%s: the median spline is ill-conditioned in %d x range(s):\n  %s", path,
                     len(lines), "\n  ".join(lines))
    return cal


def _eb_side_from_points(curve: MedianCurve, sides: dict[str, CameraSide]) -> int:
    """+1 if the EB sides' correspondence points lie left of the curve, else -1."""
    votes = 0.0
    for side in sides.values():
        if side.state_pts is not None and len(side.state_pts):
            cross = curve.closest(side.state_pts).cross
            votes += side.direction * np.nansum(np.sign(cross))
    return 1 if votes >= 0 else -1


def _gamma_from_aerial(curve: MedianCurve, folder: Path) -> YellowLineOffsets:
    from i24_calib.spline_fit import fit_line_spline, yellow_offsets

    lines = []
    for d in ("EB", "WB"):
        path = folder / f"ae_cache_{d}.csv"
        try:
            pts = np.loadtxt(path, delimiter=",", skiprows=1, usecols=(0, 1), ndmin=2)
        except (OSError, ValueError) as exc:
            raise CalibrationError(f"not a CSV of x, y points ({exc})", path=path) from None
        try:
            lines.append(fit_line_spline(pts, reference=curve.points[0]))
        except ValueError as exc:
            raise CalibrationError(f"cannot fit a spline ({exc})", path=path) from None
    try:
        return yellow_offsets(curve, lines[0], lines[1])
    except CalibrationError as exc:
        raise CalibrationError(str(exc), path=folder) from None
