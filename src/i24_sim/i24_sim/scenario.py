"""Scenario files: a validated, typed description of one synthetic run (``scenarios/*.yaml``).

Every section is a frozen dataclass; unknown keys, wrong types and out-of-range values raise
:class:`ScenarioError` naming the key (``traffic.demand_veh_h: must be > 0``).
"""

from __future__ import annotations

import dataclasses
import math
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from i24_msgs_py.classes import class_from_name
from i24_msgs_py.errors import I24Error

__all__ = [
    "DetectionConfig",
    "DriftConfig",
    "GpsConfig",
    "OutputConfig",
    "RenderConfig",
    "RoadConfig",
    "Scenario",
    "ScenarioError",
    "TrafficConfig",
    "load_scenario",
]


#: The detector model's occlusion estimates (``detections.occlusion``).
OCCLUSION_MODELS = ("raster", "boxes")

#: ``P01-P07_EB``: one side of every camera on a range of poles.
_SIDE_RANGE = re.compile(r"P(\d{2})-P(\d{2})(_EB|_WB)")

#: Longest scenario accepted (s): a day of traffic.
MAX_DURATION_S = 24 * 3600.0


class ScenarioError(I24Error, ValueError):
    """A scenario file is invalid; the message names the file and key."""


def _positive(name: str, value: float, strict: bool = True) -> None:
    if not (value > 0 if strict else value >= 0):
        raise ScenarioError(f"{name}: must be {'>' if strict else '>='} 0, got {value}")


def _fraction(name: str, value: float) -> None:
    if not 0.0 <= value <= 1.0:
        raise ScenarioError(f"{name}: must be in [0, 1], got {value}")


@dataclass(frozen=True)
class RoadConfig:
    """Where the cameras are.

    ``source: builtin`` makes a curved freeway by code; ``source: calibration`` uses a real
    calibration folder (``calibration``) and the named ``cameras`` on it (an entry
    ``P01-P40`` names every camera of poles 1 to 40 with a valid homography); ``x_max_ft``
    (> 0) ends the road there instead of at the median curve's end.
    """

    source: str = "builtin"
    calibration: str = ""
    cameras: tuple[str, ...] = ()
    poles: int = 4
    cameras_per_pole: int = 3
    pole_spacing_ft: float = 600.0
    camera_height_ft: float = 110.0
    length_ft: float = 6000.0
    curve_radius_ft: float = 6000.0
    yellow_offset_ft: float = 10.0
    lanes: int = 4
    lane_width_ft: float = 12.0
    image_width: int = 960
    image_height: int = 540
    focal_px: float = 1000.0
    x_max_ft: float = 0.0

    def validate(self) -> None:
        if self.source not in ("builtin", "calibration"):
            raise ScenarioError(f"road.source: must be 'builtin' or 'calibration', got "
                                f"{self.source!r}")
        if self.source == "calibration" and not (self.calibration and self.cameras):
            raise ScenarioError("road.calibration and road.cameras are needed with "
                                "source: calibration")
        for name in ("poles", "cameras_per_pole", "lanes", "image_width", "image_height"):
            _positive(f"road.{name}", getattr(self, name))
        for name in ("pole_spacing_ft", "camera_height_ft", "length_ft", "curve_radius_ft",
                     "yellow_offset_ft", "lane_width_ft", "focal_px"):
            _positive(f"road.{name}", getattr(self, name))
        _positive("road.x_max_ft", self.x_max_ft, strict=False)


@dataclass(frozen=True)
class TrafficConfig:
    """SUMO demand: flows per direction and a temporary bottleneck that makes a wave."""

    demand_veh_h: float = 5500.0
    warmup_s: float = 150.0
    class_mix: dict[str, float] = field(default_factory=lambda: {
        "sedan": 0.45, "midsize": 0.25, "van": 0.06, "pickup": 0.12, "semi": 0.08,
        "truck": 0.03, "motorcycle": 0.01})
    bottleneck_x_ft: float = 4200.0
    bottleneck_speed_mph: float = 10.0
    bottleneck_lanes_closed: int = 2
    bottleneck_start_s: float = -110.0   # relative to the recording start (warm-up < 0)
    bottleneck_duration_s: float = 100.0
    speed_limit_mph: float = 70.0
    #: ``{start_s: factor}``: piecewise-constant demand (``demand_veh_h`` x factor from each
    #: start, relative to the recording start; before the first, the first factor); empty:
    #: constant demand.
    demand_profile: dict[str, float] = field(default_factory=dict)
    #: how often drivers decide (s; 0: every step): 0.5 s is a human reaction time and
    #: makes SUMO several times faster on a crowded corridor
    action_step_s: float = 0.0
    #: SUMO's step (s; 0: one frame): a whole number of frames, the truth in between
    #: interpolated linearly (0.5 s runs the corridor hour ~5 times faster)
    sumo_step_s: float = 0.0

    def demand_segments(self) -> list[tuple[float, float]]:
        """``[(start_s, veh_h), ...]`` sorted by start (one segment when constant)."""
        if not self.demand_profile:
            return [(-math.inf, self.demand_veh_h)]
        pairs = sorted((float(k), v) for k, v in self.demand_profile.items())
        return [(-math.inf if i == 0 else t, self.demand_veh_h * f)
                for i, (t, f) in enumerate(pairs)]

    def validate(self) -> None:
        _positive("traffic.demand_veh_h", self.demand_veh_h)
        for key, factor in self.demand_profile.items():
            if not _is_number(key):
                raise ScenarioError(f"traffic.demand_profile.{key}: the keys are start times "
                                    "in s (numbers)")
            _positive(f"traffic.demand_profile.{key}", factor, strict=False)
        _positive("traffic.warmup_s", self.warmup_s, strict=False)
        _positive("traffic.speed_limit_mph", self.speed_limit_mph)
        _positive("traffic.action_step_s", self.action_step_s, strict=False)
        _positive("traffic.sumo_step_s", self.sumo_step_s, strict=False)
        _positive("traffic.bottleneck_speed_mph", self.bottleneck_speed_mph)
        _positive("traffic.bottleneck_duration_s", self.bottleneck_duration_s, strict=False)
        _positive("traffic.bottleneck_lanes_closed", self.bottleneck_lanes_closed, strict=False)
        if not self.class_mix or any(v < 0 for v in self.class_mix.values()):
            raise ScenarioError("traffic.class_mix: needs non-negative shares")
        if sum(self.class_mix.values()) <= 0:
            raise ScenarioError("traffic.class_mix: every share is 0 (no vehicle could be made)")
        for name in self.class_mix:
            try:
                class_from_name(name)
            except KeyError as exc:
                raise ScenarioError(f"traffic.class_mix.{name}: {exc.args[0]}") from None


@dataclass(frozen=True)
class DriftConfig:
    """Pole sway: a slow tilt plus minute-scale fluctuations (radians of camera rotation)."""

    tilt_rad_per_hour: float = 0.004
    fluctuation_rad: float = 0.003
    fluctuation_period_s: float = 90.0
    reference_noise_px: float = 1.0
    pivot: str = "camera"              # "camera" (turns about its centre) or "base" (leans)

    def validate(self) -> None:
        for name in ("tilt_rad_per_hour", "fluctuation_rad", "reference_noise_px"):
            _positive(f"drift.{name}", getattr(self, name), strict=False)
        _positive("drift.fluctuation_period_s", self.fluctuation_period_s)
        if self.pivot not in ("camera", "base"):
            raise ScenarioError(f"drift.pivot: must be 'camera' or 'base', got {self.pivot!r}")


@dataclass(frozen=True)
class RenderConfig:
    """Frames: JPEG images per camera (``enabled: false`` writes detections only)."""

    enabled: bool = True
    jpeg_quality: int = 75
    noise_sigma: float = 2.0
    blur: bool = False
    illumination: float = 0.0          # relative amplitude of slow brightness changes
    illumination_period_s: float = 40.0
    every_n_frames: int = 1            # frames only every n-th step (backgrounds need 1-2 fps)
    roadside: bool = False             # sound wall, light poles and their moving shadows
    sun_azimuth_deg: float = 135.0     # at the start, clockwise from north
    sun_elevation_deg: float = 45.0
    sun_deg_per_hour: float = 15.0     # azimuth rate (Earth's rotation)

    def validate(self) -> None:
        if self.every_n_frames < 1:
            raise ScenarioError(f"render.every_n_frames: must be >= 1, got {self.every_n_frames}")
        if not 1 <= self.jpeg_quality <= 100:
            raise ScenarioError(f"render.jpeg_quality: must be in [1, 100], got "
                                f"{self.jpeg_quality}")
        _positive("render.noise_sigma", self.noise_sigma, strict=False)
        if not 0.0 <= self.illumination < 1.0:
            raise ScenarioError(f"render.illumination: must be in [0, 1), got "
                                f"{self.illumination}")
        _positive("render.illumination_period_s", self.illumination_period_s)
        if not 5.0 <= self.sun_elevation_deg <= 90.0:
            raise ScenarioError(f"render.sun_elevation_deg: must be in [5, 90], got "
                                f"{self.sun_elevation_deg}")


@dataclass(frozen=True)
class DetectionConfig:
    """How the simulated detector errs."""

    corner_noise_px: float = 1.5
    miss_rate: float = 0.03
    far_miss_rate: float = 0.25
    far_range_ft: float = 600.0
    occluded_miss_rate: float = 0.6
    false_positives_per_frame: float = 0.2
    duplicate_rate: float = 0.03
    class_confusion: float = 0.05
    min_visible_fraction: float = 0.25
    #: how hidden each box is: ``raster`` (its pixels on a 1/4-resolution mask, per frame) or
    #: ``boxes`` (its image rectangle against the nearer ones', a block of frames at once:
    #: corridor scale; needs ``render.enabled: false``)
    occlusion: str = "raster"

    def validate(self) -> None:
        if self.occlusion not in OCCLUSION_MODELS:
            raise ScenarioError(f"detections.occlusion: must be one of "
                                f"{', '.join(OCCLUSION_MODELS)}, got {self.occlusion!r}")
        for name in ("miss_rate", "far_miss_rate", "occluded_miss_rate", "duplicate_rate",
                     "class_confusion", "min_visible_fraction"):
            _fraction(f"detections.{name}", getattr(self, name))
        for name in ("corner_noise_px", "false_positives_per_frame"):
            _positive(f"detections.{name}", getattr(self, name), strict=False)
        _positive("detections.far_range_ft", self.far_range_ft)


@dataclass(frozen=True)
class GpsConfig:
    """GPS truth artifacts of the instrumented subset (seed: ~1 s dropouts, small bias)."""

    instrumented_fraction: float = 0.1
    dropout_rate_per_s: float = 0.02
    dropout_s: float = 1.0
    bias_ft: float = 1.0

    def validate(self) -> None:
        _fraction("gps.instrumented_fraction", self.instrumented_fraction)
        for name in ("dropout_rate_per_s", "dropout_s", "bias_ft"):
            _positive(f"gps.{name}", getattr(self, name), strict=False)


@dataclass(frozen=True)
class ArtifactsConfig:
    """The real system's artifacts (seed, App. 8), all off by default.

    Attributes:
        missing_poles: pole numbers whose cameras deliver nothing.
        undefined_sides: camera-sides (``P01C01_EB``, or ``P01-P07_EB`` for that side of
            every camera on poles 1 to 7) whose reference homography is undefined (NaN), as
            the EB sides of poles 1-7 in the I-24 Video data.
        masked_regions: ``{camera_id: [[x, y], ...]}`` image polygons where the detector is
            blind (its boxes there are dropped).
        privacy_masks: ``{camera_id: [[x, y], ...]}`` image polygons blacked out in frames.
    """

    missing_poles: tuple[str, ...] = ()
    undefined_sides: tuple[str, ...] = ()
    masked_regions: dict[str, list[list[float]]] = field(default_factory=dict)
    privacy_masks: dict[str, list[list[float]]] = field(default_factory=dict)

    def side_undefined(self, name: str) -> bool:
        """Whether the camera-side ``name`` (``P03C02_EB``) is among ``undefined_sides``."""
        for entry in self.undefined_sides:
            span = _SIDE_RANGE.fullmatch(entry)
            if entry == name or (span and name.endswith(span[3]) and name[1:3].isdigit()
                                 and int(span[1]) <= int(name[1:3]) <= int(span[2])):
                return True
        return False

    def validate(self) -> None:
        for pole in self.missing_poles:
            if not pole.isdigit():
                raise ScenarioError(f"artifacts.missing_poles: {pole!r} is not a pole number")
        for side in self.undefined_sides:
            if not side.endswith(("_EB", "_WB")):
                raise ScenarioError(f"artifacts.undefined_sides: {side!r} is not like "
                                    "P01C01_EB")
        for key in ("masked_regions", "privacy_masks"):
            for cam, poly in getattr(self, key).items():
                if len(poly) < 3 or any(len(pt) != 2 for pt in poly):
                    raise ScenarioError(f"artifacts.{key}.{cam}: needs a polygon of >= 3 "
                                        "[x, y] points")


@dataclass(frozen=True)
class OutputConfig:
    """How the run is written (``detections.occlusion: boxes`` runs; the others write one
    file, every camera's truth pixel boxes, from one process).

    Attributes:
        block_s: seconds of traffic simulated, then turned into detections, at a time.
        workers: processes making detections (0: one per core).
        split_mb: start a new ``.mcap`` file of the bag past this size (0: one file).
        image_truth: also write every camera's truth pixel boxes (``truth/boxes_image``).
    """

    block_s: float = 10.0
    workers: int = 0
    split_mb: float = 0.0
    image_truth: bool = True

    def validate(self) -> None:
        _positive("output.block_s", self.block_s)
        _positive("output.workers", self.workers, strict=False)
        _positive("output.split_mb", self.split_mb, strict=False)


@dataclass(frozen=True)
class Scenario:
    """One synthetic run."""

    name: str = "default"
    duration_s: float = 60.0
    fps: float = 10.0
    start_time_s: float = 1_700_000_000.0
    road: RoadConfig = field(default_factory=RoadConfig)
    traffic: TrafficConfig = field(default_factory=TrafficConfig)
    drift: DriftConfig = field(default_factory=DriftConfig)
    render: RenderConfig = field(default_factory=RenderConfig)
    detections: DetectionConfig = field(default_factory=DetectionConfig)
    gps: GpsConfig = field(default_factory=GpsConfig)
    artifacts: ArtifactsConfig = field(default_factory=ArtifactsConfig)
    output: OutputConfig = field(default_factory=OutputConfig)

    def validate(self) -> None:
        _positive("duration_s", self.duration_s)
        if self.duration_s > MAX_DURATION_S:
            raise ScenarioError(f"duration_s: at most {MAX_DURATION_S:g} s (a day), got "
                                f"{self.duration_s:g}")
        _positive("fps", self.fps)
        if self.fps not in (1.0, 2.0, 5.0, 10.0, 15.0, 30.0):
            raise ScenarioError(f"fps: must be one of 1, 2, 5, 10, 15, 30, got {self.fps}")
        for part in (self.road, self.traffic, self.drift, self.render, self.detections,
                     self.gps, self.artifacts, self.output):
            part.validate()
        step = self.traffic.sumo_step_s or 1.0 / self.fps
        per_step = round(step * self.fps)
        if per_step < 1 or abs(per_step - step * self.fps) > 1e-9:
            raise ScenarioError(f"traffic.sumo_step_s: {step:g} s is not a whole number of "
                                f"frames at {self.fps:g} fps")
        block = round(self.output.block_s * self.fps)
        if self.detections.occlusion == "boxes" and (block < 1 or block % per_step):
            raise ScenarioError(f"output.block_s: {self.output.block_s:g} s is not a whole "
                                f"number of SUMO steps ({step:g} s)")
        if self.detections.occlusion == "boxes" and self.render.enabled:
            raise ScenarioError("detections.occlusion: boxes makes detections only; set "
                                "render.enabled: false")

    @property
    def n_frames(self) -> int:
        return int(round(self.duration_s * self.fps))


def _build(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, dict):
        raise ScenarioError(f"{where or 'scenario'}: must be a mapping")
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ScenarioError(f"{where + '.' if where else ''}{unknown[0]}: unknown key "
                            f"(known: {', '.join(sorted(known))})")
    kwargs = {}
    for key, value in data.items():
        name = f"{where}.{key}" if where else key
        kwargs[key] = _convert(hints[key], value, name)
    return cls(**kwargs)


def _convert(hint: Any, value: Any, name: str) -> Any:
    """``value`` as the field type ``hint``; a ScenarioError naming the key otherwise."""
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return _build(hint, value, name)
    origin = typing.get_origin(hint)
    ok = True
    if hint is bool:
        ok = isinstance(value, bool)
    elif hint in (int, float):
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and (
            hint is float or float(value).is_integer())
        if ok and not math.isfinite(value):
            raise ScenarioError(f"{name}: must be a finite number, got {value!r}")
        value = hint(value) if ok else value
    elif hint is str:
        ok = isinstance(value, str)
    elif origin is tuple:
        ok = isinstance(value, (list, tuple)) and all(isinstance(v, (str, int)) for v in value)
        value = tuple(str(v) for v in value) if ok else value
    elif origin is dict and name.startswith("artifacts."):
        ok = isinstance(value, dict) and all(isinstance(v, list) for v in value.values())
        value = {str(k): [list(map(float, pt)) for pt in v] for k, v in value.items()} \
            if ok else value
    elif origin is dict:
        ok = isinstance(value, dict) and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            for v in value.values())
        value = {str(k): float(v) for k, v in value.items()} if ok else value
    if not ok:
        hint_name = getattr(hint, "__name__", hint)
        extra = ""
        if hint in (int, float) and isinstance(value, str) and _is_number(value):
            extra = f" (YAML reads {value} as text: write it as 1.0e+9 style or in full)"
        raise ScenarioError(f"{name}: expected {hint_name}, got {value!r}{extra}")
    return value


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def load_scenario(path: str | Path | None = None, **overrides: Any) -> Scenario:
    """Read and validate a scenario YAML file (None: the built-in default)."""
    data: dict[str, Any] = {}
    if path is not None:
        path = Path(path)
        try:
            loaded = yaml.safe_load(path.read_text())
        except FileNotFoundError:
            raise ScenarioError(f"{path}: no such scenario file") from None
        except IsADirectoryError:
            raise ScenarioError(f"{path}: is a folder, not a scenario file") from None
        except UnicodeDecodeError:
            raise ScenarioError(f"{path}: not a text (UTF-8) file") from None
        except yaml.YAMLError as exc:
            raise ScenarioError(f"{path}: not valid YAML ({exc})") from None
        if loaded is None:
            raise ScenarioError(f"{path}: empty scenario file (an empty mapping {{}} takes "
                                "every default)")
        if not isinstance(loaded, dict):
            raise ScenarioError(f"{path}: must be a mapping of sections, got a "
                                f"{type(loaded).__name__}")
        data = loaded
    data.update(overrides)
    try:
        scenario = _build(Scenario, data, "")
        scenario.validate()
    except ScenarioError as exc:
        raise ScenarioError(f"{path or 'scenario'}: {exc}") from None
    return scenario
