"""A node's parameter file and its JSON schema, from the node's settings dataclasses.

ROS-free: ``tools/write_schemas.py`` writes ``config/<node>.param.yaml`` (the parameters at
their defaults, in ``ros2 run --params-file`` layout) and ``schema/<node>.schema.json``
(draft-07, Autoware's shape: the node's name or ``/**``, then ``ros__parameters``) from the
same :func:`~i24_msgs_py.settings.setting` declarations the node declares its parameters
from (:func:`i24_msgs_py.nodes.settings_params.declare_settings`).
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Iterable
from typing import Any

from i24_msgs_py.settings import json_schema

__all__ = ["drop_empty_strings", "parameter_file", "parameter_schema"]

_STRINGS = tuple[str, ...]


def drop_empty_strings(obj: Any) -> None:
    """Drop the empty strings of every ``tuple[str, ...]`` field of the (frozen) dataclass
    instance ``obj``: ``[""]``, ROS's spelling of an empty string array, reads as ``()``."""
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        if hints[f.name] == _STRINGS:
            object.__setattr__(obj, f.name, tuple(v for v in getattr(obj, f.name) if v))


def parameter_file(node: str, *settings: Any, omit: Iterable[str] = ()) -> dict[str, Any]:
    """``{node: {ros__parameters: {...}}}``: every field of the ``settings`` instances but
    those in ``omit`` (e.g. a default that is a path on this machine); an empty string
    tuple is written ``[""]`` (ROS reads ``[]`` in a parameter file as no value)."""
    skip = set(omit)
    params: dict[str, Any] = {}
    for obj in settings:
        for key, value in dataclasses.asdict(obj).items():
            if key not in skip:
                params[key] = (list(value) or [""]) if isinstance(value, tuple) else value
    return {node: {"ros__parameters": params}}


def parameter_schema(node: str, title: str, *classes: type,
                     no_default: Iterable[str] = ()) -> dict[str, Any]:
    """The JSON schema of :func:`parameter_file`'s layout, every field of ``classes`` a
    property (those in ``no_default`` without their default)."""
    props: dict[str, Any] = {}
    for cls in classes:
        props |= json_schema(cls)["properties"]
    for key in no_default:
        props[key].pop("default", None)
    ros = {"title": title, "type": "object", "properties": props, "additionalProperties": False}
    params = {"type": "object", "properties": {"ros__parameters": ros},
              "required": ["ros__parameters"]}
    return {"$schema": "http://json-schema.org/draft-07/schema#",
            "title": f"Parameters of {title}", "type": "object",
            "properties": {node: params, "/**": params}, "additionalProperties": False}
