"""A settings dataclass (:mod:`i24_msgs_py.settings`) as a node's ROS parameters.

Every field becomes one parameter, declared with its doc as the description and its bounds
as the descriptor's range (ROS ranges are inclusive: ``> 0`` is declared from 0 and the
dataclass refuses exactly 0) or its choices; the values build the dataclass, so a node
checks its parameters by the same rule as the YAML files and the CLIs.

A ``tuple[str, ...]`` field is a string array parameter.  ROS cannot type an empty array, so
an empty tuple is declared as ``[""]`` (as the nodes always did) and empty strings are
dropped from the value: ``cameras:=[""]``, the default, reads as ``()``.
"""

from __future__ import annotations

import dataclasses
import sys
import typing
from typing import Any, TypeVar

from rclpy.node import Node

from i24_msgs_py.errors import I24Error
from i24_msgs_py.nodes.node_tools import ParameterError, declare
from i24_msgs_py.settings import SettingSpec, setting_specs

__all__ = ["declare_settings"]

T = TypeVar("T")
_SCALARS = (bool, int, float, str)
_STRINGS = tuple[str, ...]


def declare_settings(node: Node, cls: type[T], defaults: T | None = None,
                     prefix: str = "", skip: tuple[str, ...] = ()) -> T:
    """Declare each scalar or string tuple field of the dataclass ``cls`` (as ``prefix +
    name``, default from ``defaults`` or the class), and return ``cls`` built from the
    values.  Fields in ``skip`` keep ``defaults``' value; a value the dataclass refuses is a
    ParameterError naming the parameter."""
    base = defaults if defaults is not None else cls()
    hints = typing.get_type_hints(cls)
    specs = {s.name: s for s in setting_specs(cls)}
    values: dict[str, Any] = {}
    for f in dataclasses.fields(cls):  # type: ignore[arg-type]
        strings = hints[f.name] == _STRINGS
        if f.name in skip or not (strings or hints[f.name] in _SCALARS):
            continue
        spec = specs.get(f.name, SettingSpec(name=f.name))
        default = getattr(base, f.name)
        value = declare(node, prefix + f.name, (list(default) or [""]) if strings else default,
                        spec.doc or f.name.replace("_", " "),
                        value_range=None if strings else _range(spec, hints[f.name] is int),
                        choices=None if strings else spec.choices or None)
        values[f.name] = tuple(v for v in value or () if v) if strings else value
    try:
        return dataclasses.replace(base, **values)  # type: ignore[type-var]
    except I24Error as exc:
        raise ParameterError(f"node {node.get_name()}: parameters: {exc}") from None


def _range(spec: SettingSpec, integer: bool) -> tuple[float, float] | None:
    """The descriptor's inclusive range, open ends at the type's limits."""
    lows = [v for v in (spec.gt, spec.ge) if v is not None]
    highs = [v for v in (spec.lt, spec.le) if v is not None]
    if not lows and not highs:
        return None
    end = float(2**53) if integer else sys.float_info.max     # 2**53: exact as a float
    return (max(lows) if lows else -end, min(highs) if highs else end)
