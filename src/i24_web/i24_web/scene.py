"""Tracks and images as Foxglove messages (ROS-free; the ``foxglove-sdk`` package).

:func:`track_scene` is one ``foxglove.SceneUpdate`` of a stamp: first a deletion of every
earlier entity, then one entity per track in the ``roadway`` frame (x along the median, y
across, z up; ft), a cube at the footprint's centre sized (length, width, height), blue
eastbound and orange westbound, its id the track id and its metadata the speed and status.
Foxglove's 3D panel draws them in the roadway frame.  The SDK builds a message object per
entity: the bridge sends at a bounded rate (``rate_hz``), not per graph step.
"""

from __future__ import annotations

from foxglove.messages import (
    Color,
    CompressedImage,
    CubePrimitive,
    KeyValuePair,
    Pose,
    Quaternion,
    SceneEntity,
    SceneEntityDeletion,
    SceneEntityDeletionType,
    SceneUpdate,
    Timestamp,
    Vector3,
)

from i24_msgs_py.arrays import TracksArray, TrackStatus

__all__ = ["ROADWAY_FRAME", "image_message", "track_scene"]

ROADWAY_FRAME = "roadway"
_EB, _WB = Color(r=0.08, g=0.40, b=0.75, a=0.9), Color(r=0.94, g=0.42, b=0.0, a=0.9)
_FT_S_TO_MPH = 3600 / 5280


def _stamp(stamp_ns: int) -> Timestamp:
    return Timestamp(sec=stamp_ns // 1_000_000_000, nsec=stamp_ns % 1_000_000_000)


def track_scene(tracks: TracksArray, frame_id: str = ROADWAY_FRAME) -> SceneUpdate:
    """The tracks of one stamp as a scene update (replacing the previous stamp's)."""
    at = _stamp(int(tracks.stamp_ns))
    centre = tracks.x + tracks.direction * tracks.length.astype(float) / 2
    up = Quaternion(x=0.0, y=0.0, z=0.0, w=1.0)
    entities = [
        SceneEntity(
            timestamp=at, frame_id=frame_id, id=str(int(i)),
            cubes=[CubePrimitive(pose=Pose(position=Vector3(x=float(c), y=float(y),
                                                            z=float(h) / 2), orientation=up),
                                 size=Vector3(x=float(ln), y=float(w), z=float(h)),
                                 color=_EB if d > 0 else _WB)],
            metadata=[KeyValuePair(key="speed_mph", value=f"{abs(v) * _FT_S_TO_MPH:.0f}"),
                      KeyValuePair(key="status", value=TrackStatus(int(s)).name.lower())])
        for i, c, y, ln, w, h, v, d, s in zip(
            tracks.ids, centre, tracks.y, tracks.length, tracks.width, tracks.height,
            tracks.speed, tracks.direction, tracks.status, strict=True)]
    return SceneUpdate(deletions=[SceneEntityDeletion(timestamp=at,
                                                      type=SceneEntityDeletionType.All)],
                       entities=entities)


def image_message(stamp_ns: int, camera_id: str, data: bytes, fmt: str = "jpeg"
                  ) -> CompressedImage:
    """A camera's compressed frame (its frame: the camera id)."""
    return CompressedImage(timestamp=_stamp(stamp_ns), frame_id=camera_id, data=data,
                           format=fmt)
