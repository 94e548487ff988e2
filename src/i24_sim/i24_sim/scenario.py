"""Scenario files: a validated, typed description of one synthetic run (``scenarios/*.yaml``).

Every section is a frozen dataclass whose fields declare their ranges and choices
(:func:`i24_msgs_py.settings.setting`); unknown keys, wrong types and out-of-range values
raise :class:`ScenarioError` naming the key (``traffic.demand_veh_h: must be > 0``).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from i24_msgs_py.classes import class_from_name
from i24_msgs_py.errors import I24Error
from i24_msgs_py.settings import bind, check_settings, is_number, read_yaml_mapping, setting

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


def _check(section: Any, where: str) -> None:
    check_settings(section, where, ScenarioError)


@dataclass(frozen=True)
class RoadConfig:
    """Where the cameras are.

    ``source: builtin`` makes a curved freeway by code; ``source: calibration`` uses a real
    calibration folder (``calibration``) and the named ``cameras`` on it (an entry
    ``P01-P40`` names every camera of poles 1 to 40 with a valid homography); ``x_max_ft``
    (> 0) ends the road there instead of at the median curve's end.
    """

    source: str = setting("builtin", choices=("builtin", "calibration"))
    calibration: str = ""
    cameras: tuple[str, ...] = ()
    poles: int = setting(4, gt=0)
    cameras_per_pole: int = setting(3, gt=0)
    pole_spacing_ft: float = setting(600.0, gt=0)
    camera_height_ft: float = setting(110.0, gt=0)
    length_ft: float = setting(6000.0, gt=0)
    curve_radius_ft: float = setting(6000.0, gt=0)
    yellow_offset_ft: float = setting(10.0, gt=0)
    lanes: int = setting(4, gt=0)
    lane_width_ft: float = setting(12.0, gt=0)
    image_width: int = setting(960, gt=0)
    image_height: int = setting(540, gt=0)
    focal_px: float = setting(1000.0, gt=0)
    x_max_ft: float = setting(0.0, ge=0)

    def validate(self) -> None:
        _check(self, "road")
        if self.source == "calibration" and not (self.calibration and self.cameras):
            raise ScenarioError("road.calibration and road.cameras are needed with "
                                "source: calibration")


@dataclass(frozen=True)
class TrafficConfig:
    """SUMO demand: flows per direction and a temporary bottleneck that makes a wave."""

    demand_veh_h: float = setting(5500.0, gt=0)
    warmup_s: float = setting(150.0, ge=0)
    class_mix: dict[str, float] = field(default_factory=lambda: {
        "sedan": 0.45, "midsize": 0.25, "van": 0.06, "pickup": 0.12, "semi": 0.08,
        "truck": 0.03, "motorcycle": 0.01})
    bottleneck_x_ft: float = 4200.0
    bottleneck_speed_mph: float = setting(10.0, gt=0)
    bottleneck_lanes_closed: int = setting(2, ge=0)
    bottleneck_start_s: float = -110.0   # relative to the recording start (warm-up < 0)
    bottleneck_duration_s: float = setting(100.0, ge=0)
    speed_limit_mph: float = setting(70.0, gt=0)
    #: ``{start_s: factor}``: piecewise-constant demand (``demand_veh_h`` x factor from each
    #: start, relative to the recording start; before the first, the first factor); empty:
    #: constant demand.
    demand_profile: dict[str, float] = field(default_factory=dict)
    #: how often drivers decide (s; 0: every step): 0.5 s is a human reaction time and
    #: makes SUMO several times faster on a crowded corridor
    action_step_s: float = setting(0.0, ge=0)
    #: SUMO's step (s; 0: one frame): a whole number of frames, the truth in between
    #: interpolated linearly (0.5 s runs the corridor hour ~5 times faster)
    sumo_step_s: float = setting(0.0, ge=0)

    def demand_segments(self) -> list[tuple[float, float]]:
        """``[(start_s, veh_h), ...]`` sorted by start (one segment when constant)."""
        if not self.demand_profile:
            return [(-math.inf, self.demand_veh_h)]
        pairs = sorted((float(k), v) for k, v in self.demand_profile.items())
        return [(-math.inf if i == 0 else t, self.demand_veh_h * f)
                for i, (t, f) in enumerate(pairs)]

    def validate(self) -> None:
        _check(self, "traffic")
        for key, factor in self.demand_profile.items():
            if not is_number(key):
                raise ScenarioError(f"traffic.demand_profile.{key}: the keys are start times "
                                    "in s (numbers)")
            if factor < 0:
                raise ScenarioError(f"traffic.demand_profile.{key}: must be >= 0, got "
                                    f"{factor}")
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

    tilt_rad_per_hour: float = setting(0.004, ge=0)
    fluctuation_rad: float = setting(0.003, ge=0)
    fluctuation_period_s: float = setting(90.0, gt=0)
    reference_noise_px: float = setting(1.0, ge=0)
    #: ``camera`` (turns about its centre) or ``base`` (leans)
    pivot: str = setting("camera", choices=("camera", "base"))

    def validate(self) -> None:
        _check(self, "drift")


@dataclass(frozen=True)
class RenderConfig:
    """Frames: JPEG images per camera (``enabled: false`` writes detections only)."""

    enabled: bool = True
    jpeg_quality: int = setting(75, ge=1, le=100)
    noise_sigma: float = setting(2.0, ge=0)
    blur: bool = False
    #: relative amplitude of slow brightness changes
    illumination: float = setting(0.0, ge=0, lt=1)
    illumination_period_s: float = setting(40.0, gt=0)
    #: frames only every n-th step (backgrounds need 1-2 fps)
    every_n_frames: int = setting(1, ge=1)
    roadside: bool = False             # sound wall, light poles and their moving shadows
    #: readable licence plates on every vehicle's end faces (their truth in truth.npz)
    plates: bool = False
    #: a camera whose view shows a house and people walking on the shoulder (their truth:
    #: ``redactions.json`` beside the bag; i24_sim.private); empty: none
    house_camera: str = ""
    pedestrians: int = setting(3, ge=0, le=50)
    sun_azimuth_deg: float = 135.0     # at the start, clockwise from north
    sun_elevation_deg: float = setting(45.0, ge=5, le=90)
    sun_deg_per_hour: float = 15.0     # azimuth rate (Earth's rotation)

    def validate(self) -> None:
        _check(self, "render")


@dataclass(frozen=True)
class DetectionConfig:
    """How the simulated detector errs."""

    corner_noise_px: float = setting(1.5, ge=0)
    miss_rate: float = setting(0.03, ge=0, le=1)
    far_miss_rate: float = setting(0.25, ge=0, le=1)
    far_range_ft: float = setting(600.0, gt=0)
    occluded_miss_rate: float = setting(0.6, ge=0, le=1)
    false_positives_per_frame: float = setting(0.2, ge=0)
    duplicate_rate: float = setting(0.03, ge=0, le=1)
    class_confusion: float = setting(0.05, ge=0, le=1)
    min_visible_fraction: float = setting(0.25, ge=0, le=1)
    #: how hidden each box is: ``raster`` (its pixels on a 1/4-resolution mask, per frame) or
    #: ``boxes`` (its image rectangle against the nearer ones', a block of frames at once:
    #: corridor scale; needs ``render.enabled: false``)
    occlusion: str = setting("raster", choices=OCCLUSION_MODELS)
    #: boxes of every vehicle in the image, as a real detector sees them: also those cut by
    #: the image border and those outside the camera-sides' extents (the redactor needs
    #: them: their plates show); default only the boxes wholly inside a side's extent
    whole_frame: bool = False

    def validate(self) -> None:
        _check(self, "detections")


@dataclass(frozen=True)
class GpsConfig:
    """GPS truth artifacts of the instrumented subset (seed: ~1 s dropouts, small bias)."""

    instrumented_fraction: float = setting(0.1, ge=0, le=1)
    dropout_rate_per_s: float = setting(0.02, ge=0)
    dropout_s: float = setting(1.0, ge=0)
    bias_ft: float = setting(1.0, ge=0)

    def validate(self) -> None:
        _check(self, "gps")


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

    block_s: float = setting(10.0, gt=0)
    workers: int = setting(0, ge=0)
    split_mb: float = setting(0.0, ge=0)
    image_truth: bool = True

    def validate(self) -> None:
        _check(self, "output")


@dataclass(frozen=True)
class Scenario:
    """One synthetic run."""

    name: str = "default"
    duration_s: float = setting(60.0, gt=0)
    fps: float = setting(10.0, gt=0)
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
        if self.duration_s > MAX_DURATION_S:
            raise ScenarioError(f"duration_s: at most {MAX_DURATION_S:g} s (a day), got "
                                f"{self.duration_s:g}")
        _check(self, "")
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


def load_scenario(path: str | Path | None = None, **overrides: Any) -> Scenario:
    """Read and validate a scenario YAML file (None: the built-in default)."""
    data: dict[str, Any] = {}
    if path is not None:
        path = Path(path)
        data = read_yaml_mapping(path, ScenarioError, "scenario")
    data.update(overrides)
    try:
        scenario = bind(Scenario, data, "", ScenarioError)
        scenario.validate()
    except ScenarioError as exc:
        raise ScenarioError(f"{path or 'scenario'}: {exc}") from None
    return scenario
