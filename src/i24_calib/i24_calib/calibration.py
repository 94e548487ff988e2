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
import math
import re
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np

from i24_calib.boxes import (
    RoadwayBoxSet,
    image_to_roadway_boxes,
    roadway_to_state_corners,
    state_corners_to_image,
)
from i24_calib.curve import MedianCurve
from i24_calib.roadway import RoadwaySystem
from i24_calib.validity import Invalid
from i24_calib.yellow import YellowLineOffsets
from i24_msgs_py.classes import MEAN_SIZE_FT, NUM_CLASSES, VehicleClass, class_from_name
from i24_msgs_py.errors import I24Error

__all__ = ["SIDE_NAME", "Calibration", "CameraSide", "load_class_sizes", "parse_side_name",
           "side_name"]

FORMAT = "i24-calibration"
#: Boxes converted per block: small enough for the temporaries to stay in cache.
_CHUNK = 8192
_DIRECTIONS = {"EB": 1, "WB": -1}
#: A camera-side name: camera id ``PxxCxx`` and direction ``EB`` / ``WB``, nothing else.
SIDE_NAME = re.compile(r"^(P\d{2}C\d{2})_(EB|WB)$")
_EXTENT_FIELDS = 4
_LOG = logging.getLogger(__name__)


def side_name(camera_id: str, direction: int) -> str:
    """``P01C01`` and +1 -> ``P01C01_EB``."""
    return f"{camera_id}_{'EB' if direction > 0 else 'WB'}"


def parse_side_name(name: str, where: str) -> tuple[str, int]:
    """``P01C01_EB`` -> (``P01C01``, +1); anything else (``P08C01_eb``, ``P08C01``) is an
    :class:`I24Error` naming ``where`` (the file, line or option it came from)."""
    match = SIDE_NAME.match(name) if isinstance(name, str) else None
    if match is None:
        raise I24Error(f"{where}: camera-side {name!r} is not of the form PxxCxx_EB or "
                       "PxxCxx_WB")
    return match.group(1), _DIRECTIONS[match.group(2)]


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
            raise I24Error(f"camera-side {self.camera_id}: direction must be +1 or -1")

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
    data = json.loads(Path(path).read_text())
    try:
        sizes = data["class_size"]
    except KeyError:
        raise I24Error(f"{path}: no 'class_size' entry") from None
    return {class_from_name(k): (float(v[0]), float(v[1]), float(v[2])) for k, v in sizes.items()}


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
            raise I24Error(f"no camera-side {name} in the calibration "
                           f"({len(self.sides)} sides)") from None

    @property
    def camera_ids(self) -> list[str]:
        return sorted({s.camera_id for s in self.sides.values()})

    def class_heights(self, classes: np.ndarray) -> np.ndarray:
        """(N,) ft mean height of each box's class (the calibration's sizes, else the
        embedded table); an unknown class id is an error naming it."""
        cls = np.asarray(classes).reshape(-1)
        table = np.array([self.class_sizes.get(VehicleClass(k), MEAN_SIZE_FT[VehicleClass(k)])[2]
                          for k in range(NUM_CLASSES)])
        bad = ~np.isin(cls, np.arange(NUM_CLASSES))
        if bad.any():
            raise I24Error(f"classes: unknown vehicle class id {cls[bad][0].item()!r} "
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
            raise I24Error(f"classes: {len(heights)} class ids for {len(corners)} boxes")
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
            raise I24Error(f"{path}: no such calibration folder")
        raise I24Error(f"{path}: not a calibration folder (no calibration.json or "
                       "correspondences.json)")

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
        corr = _read_json(path / "correspondences.json")
        splines = _read_json(path / "splines.json")
        try:
            m = splines["median_tck"]
            tck = (np.array(m["t"]), [np.array(c) for c in m["c"]], int(m["k"]))
        except (KeyError, TypeError) as exc:
            raise I24Error(f"{path / 'splines.json'}: no valid 'median_tck' ({exc})") from None
        curve = MedianCurve.from_tck(tck, float(tck[0][0]), float(tck[0][-1]), ds=ds)
        extents = _read_extents(path / "camera_extents.config")
        sides = {}
        for name, entry in corr.items():
            camera_id, direction = parse_side_name(name, str(path / "correspondences.json"))
            try:
                sides[name] = CameraSide(
                    camera_id, direction, np.array(entry["H"], dtype=np.float64),
                    np.array(entry["P"], dtype=np.float64), extents.get(name),
                    np.array(entry["corr_pts_px"], dtype=np.float64).reshape(-1, 2),
                    np.array(entry["space_pts_ft"], dtype=np.float64).reshape(-1, 2))
            except (KeyError, ValueError) as exc:
                raise I24Error(f"{path / 'correspondences.json'}: side {name}: {exc}") from None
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
                          "h": _nan_list(s.h), "p": _nan_list(s.p),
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
        doc = _read_json(path / "calibration.json")
        if doc.get("format") != FORMAT:
            raise I24Error(f"{path / 'calibration.json'}: 'format' is not {FORMAT!r}")
        try:
            with np.load(path / "roadway.npz", allow_pickle=False) as z:
                curve = MedianCurve(z["points"], z["tangents"], ds=float(z["ds"]),
                                    u0=float(z["u0"]))
                yellow = (YellowLineOffsets(float(z["gamma_x0"]), float(z["gamma_step"]),
                                            z["gamma_eb"], z["gamma_wb"])
                          if "gamma_eb" in z else None)
        except (OSError, KeyError, ValueError) as exc:
            raise I24Error(f"{path / 'roadway.npz'}: {exc}") from None
        where = str(path / "calibration.json")
        sides = {name: _own_side(name, s, where) for name, s in doc.get("sides", {}).items()}
        try:
            sizes = {class_from_name(k): tuple(v) for k, v in doc.get("class_sizes", {}).items()}
            eb_side, scale = int(doc["eb_side"]), float(doc.get("image_scale", 1.0))
        except (KeyError, TypeError, ValueError) as exc:
            raise I24Error(f"{where}: bad or missing class_sizes / eb_side / image_scale "
                           f"({exc!r})") from None
        system = RoadwaySystem(curve, eb_side, yellow)
        return _reported(cls(system, sides, sizes, scale), path)


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except FileNotFoundError:
        raise I24Error(f"{path}: no such file") from None
    except json.JSONDecodeError as exc:
        raise I24Error(f"{path}: not valid JSON ({exc})") from None


def _own_side(name: str, s: Any, where: str) -> CameraSide:
    """One entry of ``calibration.json``'s ``sides``; its key must name its camera and
    direction."""
    camera_id, direction = parse_side_name(name, where)
    try:
        if s["camera_id"] != camera_id or int(s["direction"]) != direction:
            raise I24Error(f"{where}: side {name}: camera_id {s['camera_id']!r} and direction "
                           f"{s['direction']!r} do not match its name")
        extent = tuple(s["extent"]) if s.get("extent") else None
        pts = [None if s.get(k) is None else np.array(s[k], dtype=np.float64).reshape(-1, 2)
               for k in ("image_pts", "state_pts")]
        return CameraSide(camera_id, direction, _from_list(s["h"]), _from_list(s["p"]),
                          extent, *pts)
    except (KeyError, TypeError, ValueError) as exc:
        raise I24Error(f"{where}: side {name}: bad or missing field ({exc!r})") from None


def _read_extents(path: Path) -> dict[str, tuple[float, float, float, float]]:
    """``NAME=xmin,xmax,ymin,ymax`` lines, ``#`` comments and blank lines skipped (missing
    file: no extents); any other line is an error naming the file and line."""
    if not path.is_file():
        return {}
    out = {}
    for number, line in enumerate(path.read_text().splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        where = f"{path} line {number}"
        name, eq, values = text.partition("=")
        fields_ = values.split(",")
        if not eq or len(fields_) != _EXTENT_FIELDS:
            raise I24Error(f"{where}: expected NAME=xmin,xmax,ymin,ymax, got {text!r}")
        parse_side_name(name.strip(), where)
        try:
            nums = [float(v) for v in fields_]
        except ValueError:
            raise I24Error(f"{where}: not a number in {values!r}") from None
        out[name.strip()] = (nums[0], nums[1], nums[2], nums[3])
    return out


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
        pts = np.loadtxt(folder / f"ae_cache_{d}.csv", delimiter=",", skiprows=1,
                         usecols=(0, 1))
        lines.append(fit_line_spline(pts, reference=curve.points[0]))
    return yellow_offsets(curve, lines[0], lines[1])


def _nan_list(a: np.ndarray) -> list[Any]:
    return [[None if not math.isfinite(v) else float(v) for v in row] for row in a.tolist()]


def _from_list(rows: list[list[float | None]]) -> np.ndarray:
    return np.array([[np.nan if v is None else v for v in row] for row in rows], dtype=float)
