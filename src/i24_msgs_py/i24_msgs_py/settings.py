"""Typed settings: a config dataclass declares each field's type, range and choices once.

A field made with :func:`setting` carries its rule in the dataclass metadata; from that one
declaration come

- :func:`check_settings`: the range/choice check, for ``__post_init__`` or ``validate``;
- :func:`bind`: a dataclass from a YAML/JSON mapping, converted by the type hints, unknown
  keys and wrong types refused by dotted name (``road.poles: expected int, got 2.5``);
- :func:`load_settings`: the same from a YAML file, every failure naming the file;
- :func:`setting_specs` / :func:`json_schema`: the fields as data, for ROS parameter
  descriptors (``i24_msgs_py.nodes.node_tools.declare_settings``) and for the JSON schema
  beside a node's parameter file (Autoware's ``schema/*.schema.json``).

Supported field types: ``bool``, ``int``, ``float``, ``str``, ``tuple[str, ...]``,
``dict[str, float]``, ``dict[str, list[list[float]]]`` and nested settings dataclasses.
"""

from __future__ import annotations

import dataclasses
import json
import math
import typing
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import yaml

from i24_msgs_py.errors import ConfigError, I24Error

__all__ = ["ConfigError", "SettingSpec", "bind", "check_settings", "is_number", "json_schema",
           "load_settings", "read_json_mapping", "read_yaml_mapping", "setting", "setting_specs",
           "yaml_problem"]

T = TypeVar("T")
_KEY = "i24_setting"


@dataclass(frozen=True)
class SettingSpec:
    """One field's rule: bounds (``gt``/``ge`` below, ``lt``/``le`` above), or choices."""

    name: str = ""
    default: Any = None
    doc: str = ""
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    choices: tuple[str, ...] = ()

    def check(self, value: Any, where: str, error: type[Exception]) -> None:
        """Raise ``error("where: must be ...")`` unless ``value`` keeps the rule."""
        if self.choices and value not in self.choices:
            raise error(f"{where}: must be one of {', '.join(self.choices)}, got {value!r}")
        low_ok = (self.gt is None or value > self.gt) and (self.ge is None or value >= self.ge)
        high_ok = (self.lt is None or value < self.lt) and (self.le is None or value <= self.le)
        if not (low_ok and high_ok):
            raise error(f"{where}: must be {self.describe()}, got {value}")

    def describe(self) -> str:
        """``> 0``, ``>= 1``, ``in [0, 1]``, ``in [0, 1)``..."""
        low = (f"({self.gt:g}" if self.gt is not None else
               f"[{self.ge:g}" if self.ge is not None else None)
        high = (f"{self.lt:g})" if self.lt is not None else
                f"{self.le:g}]" if self.le is not None else None)
        if low and high:
            return f"in {low}, {high}"
        if low:
            return f"{'>' if self.gt is not None else '>='} {low[1:]}"
        if high:
            return f"{'<' if self.lt is not None else '<='} {high[:-1]}"
        return "any value"


def setting(default: Any, *, doc: str = "", gt: float | None = None,
            ge: float | None = None, lt: float | None = None, le: float | None = None,
            choices: Sequence[str] = ()) -> Any:
    """A dataclass field with its rule; mutable defaults (dict) are copied per instance."""
    spec = SettingSpec(doc=doc, gt=gt, ge=ge, lt=lt, le=le, choices=tuple(choices))
    if isinstance(default, (dict, list)):
        return dataclasses.field(default_factory=lambda: type(default)(default),
                                 metadata={_KEY: spec})
    return dataclasses.field(default=default, metadata={_KEY: spec})


def setting_specs(cls: type) -> list[SettingSpec]:
    """Each ruled field of ``cls`` (a dataclass type) with its name and default."""
    specs = []
    for f in dataclasses.fields(cls):
        spec = f.metadata.get(_KEY)
        if spec is None:
            continue
        default = f.default_factory() if f.default is dataclasses.MISSING \
            and f.default_factory is not dataclasses.MISSING else f.default
        specs.append(dataclasses.replace(spec, name=f.name, default=default))
    return specs


def check_settings(obj: Any, where: str = "", error: type[Exception] = ConfigError) -> None:
    """Check every ruled field of the dataclass instance ``obj`` (``where``: its prefix)."""
    for spec in setting_specs(type(obj)):
        spec.check(getattr(obj, spec.name), f"{where}.{spec.name}" if where else spec.name,
                   error)


def bind(cls: type[T], data: Any, where: str = "", error: type[Exception] = ConfigError) -> T:
    """``cls(**data)`` with every value converted by its type hint (nested dataclasses
    from nested mappings); unknown keys and wrong types raise ``error`` by dotted name."""
    if not isinstance(data, dict):
        raise error(f"{where or 'config'}: must be a mapping, got {type(data).__name__}")
    hints = typing.get_type_hints(cls)
    known = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(data) - known)
    if unknown:
        raise error(f"{where + '.' if where else ''}{unknown[0]}: unknown key "
                    f"(known: {', '.join(sorted(known))})")
    kwargs = {key: _convert(hints[key], value, f"{where}.{key}" if where else key, error)
              for key, value in data.items()}
    return cls(**kwargs)


def read_yaml_mapping(path: str | Path, error: type[Exception] = ConfigError,
                      what: str = "config") -> dict[str, Any]:
    """The YAML mapping in ``path``; a missing, unreadable, invalid, empty or non-mapping
    file raises ``error`` naming it."""

    def parse(text: str) -> Any:
        try:
            return yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise error(f"{path}: not valid YAML ({yaml_problem(exc)})") from None

    loaded = _read(Path(path), parse, error, what)
    if loaded is None:
        raise error(f"{path}: empty {what} file (an empty mapping {{}} takes every default)")
    if not isinstance(loaded, dict):
        raise error(f"{path}: must be a mapping, got a {type(loaded).__name__}")
    return loaded


def read_json_mapping(path: str | Path, error: type[Exception] = ConfigError,
                      what: str = "JSON") -> dict[str, Any]:
    """The JSON object in ``path``; a missing, unreadable, invalid or non-object file raises
    ``error`` naming it."""

    def parse(text: str) -> Any:
        try:
            return json.loads(text)
        except json.JSONDecodeError as exc:
            raise error(f"{path}: not valid JSON ({exc})") from None

    loaded = _read(Path(path), parse, error, what)
    if not isinstance(loaded, dict):
        raise error(f"{path}: must be a JSON object, got a {type(loaded).__name__}")
    return loaded


def _read(path: Path, parse: Callable[[str], Any], error: type[Exception], what: str) -> Any:
    """``parse`` of the text in ``path``; reading failures raise ``error`` naming it."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise error(f"{path}: no such {what} file") from None
    except IsADirectoryError:
        raise error(f"{path}: is a folder, not a {what} file") from None
    except UnicodeDecodeError:
        raise error(f"{path}: not a text (UTF-8) file") from None
    except OSError as exc:
        raise error(f"{path}: cannot read the {what} file ({exc.strerror or exc})") from None
    return parse(text)


def yaml_problem(exc: yaml.YAMLError) -> str:
    """A YAML error on one line: ``line 2, column 1: expected ',' or ']', but got ...``."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    where = f"line {mark.line + 1}, column {mark.column + 1}: " if mark is not None else ""
    return " ".join(f"{where}{problem}".split())


def load_settings(cls: type[T], path: str | Path, error: type[Exception] = ConfigError,
                  what: str = "config") -> T:
    """:func:`bind` the YAML mapping in ``path``; every error names the file."""
    data = read_yaml_mapping(path, error, what)
    try:
        return bind(cls, data, "", error)
    except I24Error as exc:
        raise error(f"{path}: {exc}") from None


def json_schema(cls: type, title: str = "") -> dict[str, Any]:
    """A JSON schema (draft-07) of ``cls``'s fields: types, defaults, bounds, choices."""
    hints = typing.get_type_hints(cls)
    specs = {s.name: s for s in setting_specs(cls)}
    props: dict[str, Any] = {}
    for f in dataclasses.fields(cls):
        prop = _schema_type(hints[f.name])
        spec = specs.get(f.name)
        if spec is not None:
            prop["default"] = list(spec.default) if isinstance(spec.default, tuple) \
                else spec.default
            prop |= {k: v for k, v in (("description", spec.doc),
                                       ("exclusiveMinimum", spec.gt), ("minimum", spec.ge),
                                       ("exclusiveMaximum", spec.lt), ("maximum", spec.le))
                     if v not in (None, "")}
            if spec.choices:
                prop["enum"] = list(spec.choices)
        props[f.name] = prop
    return {"$schema": "http://json-schema.org/draft-07/schema#",
            "title": title or cls.__name__, "type": "object", "properties": props,
            "additionalProperties": False}


def _schema_type(hint: Any) -> dict[str, Any]:
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return json_schema(hint)
    simple = {bool: "boolean", int: "integer", float: "number", str: "string"}
    if hint in simple:
        return {"type": simple[hint]}
    if typing.get_origin(hint) is tuple:
        return {"type": "array", "items": {"type": "string"}}
    return {"type": "object"}


def _convert(hint: Any, value: Any, name: str, error: type[Exception]) -> Any:
    """``value`` as the field type ``hint``; ``error`` naming the key otherwise."""
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return bind(hint, value, name, error)
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    ok = True
    if hint is bool:
        ok = isinstance(value, bool)
    elif hint in (int, float):
        ok = _is_real(value) and (hint is float or float(value).is_integer())
        if ok and not math.isfinite(value):
            raise error(f"{name}: must be a finite number, got {value!r}")
        value = hint(value) if ok else value
    elif hint is str:
        ok = isinstance(value, str)
    elif origin is tuple:
        ok = isinstance(value, (list, tuple)) and all(isinstance(v, (str, int)) for v in value)
        value = tuple(str(v) for v in value) if ok else value
    elif origin is dict and args[1] is float:
        ok = isinstance(value, dict) and all(
            _is_real(v) and math.isfinite(v) for v in value.values())
        value = {str(k): float(v) for k, v in value.items()} if ok else value
    elif origin is dict:                                  # dict[str, list[list[float]]]
        ok = isinstance(value, dict) and all(
            isinstance(v, list) and all(isinstance(p, list) and all(map(_is_real, p))
                                        for p in v) for v in value.values())
        value = {str(k): [list(map(float, p)) for p in v] for k, v in value.items()} \
            if ok else value
    if not ok:
        extra = ""
        if hint in (int, float) and isinstance(value, str) and is_number(value):
            extra = f" (YAML reads {value} as text: write it as 1.0e+9 style or in full)"
        raise error(f"{name}: expected {getattr(hint, '__name__', hint)}, got {value!r}{extra}")
    return value


def _is_real(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def is_number(text: str) -> bool:
    """Whether ``text`` reads as a float (YAML leaves ``1e9`` a string)."""
    try:
        float(text)
    except ValueError:
        return False
    return True
