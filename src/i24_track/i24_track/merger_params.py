"""The parameters of ``i24-track-merger``, declared once (ROS-free).

:class:`MergerNodeSettings` holds the node's own; the hand-off's are the fields of
:class:`~i24_track.shard_merge.MergeConfig`.  From the two come the ROS parameter
descriptors, ``config/track_merger.param.yaml`` and ``schema/track_merger.schema.json``
(``tools/write_schemas.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from i24_msgs_py import param_files
from i24_msgs_py.errors import ConfigError
from i24_msgs_py.settings import check_settings, setting
from i24_track.shard_merge import MergeConfig
from i24_track.shards import Shard, check_shards, parse_shard

__all__ = ["NODE_NAME", "MergerNodeSettings", "parameter_file", "parameter_schema"]

NODE_NAME = "track_merger"


@dataclass(frozen=True)
class MergerNodeSettings:
    """The node's own parameters (the hand-off's are a :class:`MergeConfig`)."""

    shards: tuple[str, ...] = setting((), doc="every tracker shard, each NAME:INDEX:"
                                      "DIRECTION:X_MIN:X_MAX:OVERLAP (i24_track.shards)")
    latency_window_s: float = setting(0.5, ge=0, le=10, doc="longest wait for a shard's "
                                      "tracks of a stamp once another shard's came (s)")
    markers_every: int = setting(5, ge=0, le=1000,
                                 doc="publish markers every n-th step (0 = never)")

    def __post_init__(self) -> None:
        check_settings(self)

    def shard_list(self) -> list[Shard]:
        """The shards, parsed and checked to tile the road."""
        if not self.shards:
            raise ConfigError("parameter 'shards' is required (the tracker shards' specs)")
        shards = [parse_shard(s, f"parameter 'shards'[{k}]") for k, s in enumerate(self.shards)]
        check_shards(shards)
        return shards


def parameter_file() -> dict[str, Any]:
    """``config/track_merger.param.yaml``'s content: every parameter at its default."""
    return param_files.parameter_file(NODE_NAME, MergerNodeSettings(), MergeConfig())


def parameter_schema() -> dict[str, Any]:
    """The JSON schema of the parameter file (draft-07, Autoware's shape)."""
    return param_files.parameter_schema(NODE_NAME, "i24-track-merger", MergerNodeSettings,
                                        MergeConfig)
