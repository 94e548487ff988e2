"""``i24_msgs_py.settings``: one declaration per field gives the check, the binder, the
YAML loader and the JSON schema."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from i24_msgs_py.errors import I24Error
from i24_msgs_py.settings import (
    ConfigError,
    bind,
    check_settings,
    json_schema,
    load_settings,
    setting,
    setting_specs,
)


@dataclass(frozen=True)
class Inner:
    rate: float = setting(0.5, ge=0, le=1, doc="a share")
    mode: str = setting("fast", choices=("fast", "slow"))

    def __post_init__(self) -> None:
        check_settings(self, "inner")


@dataclass(frozen=True)
class Outer:
    count: int = setting(3, gt=0)
    window_s: float = setting(1.0, ge=0, lt=10)
    names: tuple[str, ...] = ()
    shares: dict[str, float] = setting({"a": 1.0})
    polygons: dict[str, list[list[float]]] = field(default_factory=dict)
    flag: bool = False
    inner: Inner = field(default_factory=Inner)


def test_error_is_i24_and_value_error() -> None:
    assert issubclass(ConfigError, I24Error) and issubclass(ConfigError, ValueError)


def test_bind_converts_by_type_hint() -> None:
    cfg = bind(Outer, {"count": 4.0, "window_s": 2, "names": ["x", 7],
                       "shares": {"b": 2}, "polygons": {"c": [[1, 2], [3, 4]]},
                       "inner": {"rate": 1, "mode": "slow"}})
    assert cfg.count == 4 and isinstance(cfg.count, int)
    assert cfg.window_s == 2.0 and isinstance(cfg.window_s, float)
    assert cfg.names == ("x", "7") and cfg.shares == {"b": 2.0}
    assert cfg.polygons == {"c": [[1.0, 2.0], [3.0, 4.0]]}
    assert cfg.inner == Inner(rate=1.0, mode="slow")


@pytest.mark.parametrize(("data", "message"), [
    ({"cuont": 1}, r"cuont: unknown key \(known: count, flag, inner, names, polygons"),
    ({"count": 2.5}, r"count: expected int, got 2\.5"),
    ({"count": True}, r"count: expected int, got True"),
    ({"count": "1e3"}, r"count: expected int, got '1e3' \(YAML reads 1e3 as text"),
    ({"window_s": float("inf")}, r"window_s: must be a finite number"),
    ({"flag": "yes"}, r"flag: expected bool"),
    ({"shares": {"a": "x"}}, r"shares: expected dict"),
    ({"polygons": {"c": [[1, "y"]]}}, r"polygons: expected dict"),
    ({"inner": {"rate": 1.5}}, r"inner\.rate: must be in \[0, 1\], got 1\.5"),
    ({"inner": {"mode": "medium"}}, r"inner\.mode: must be one of fast, slow, got 'medium'"),
    ({"inner": {"spin": 1}}, r"inner\.spin: unknown key"),
    ({"inner": [1]}, r"inner: must be a mapping, got list"),
])
def test_bind_refuses_by_dotted_name(data: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        bind(Outer, data)


@pytest.mark.parametrize(("changes", "message"), [
    ({"count": 0}, r"outer\.count: must be > 0, got 0"),
    ({"window_s": 10.0}, r"outer\.window_s: must be in \[0, 10\), got 10\.0"),
    ({"window_s": -1.0}, r"outer\.window_s: must be in \[0, 10\), got -1\.0"),
])
def test_check_settings_names_the_rule(changes: dict, message: str) -> None:
    cfg = Outer(**changes)          # Outer checks nothing itself: the caller decides when
    with pytest.raises(ConfigError, match=message):
        check_settings(cfg, "outer")


def test_mutable_defaults_are_copied() -> None:
    a, b = Outer(), Outer()
    a.shares["z"] = 1.0
    assert b.shares == {"a": 1.0}


def test_load_settings_names_the_file(tmp_path: Path) -> None:
    good = tmp_path / "good.yaml"
    good.write_text("count: 5\ninner: {mode: slow}\n")
    assert load_settings(Outer, good) == Outer(count=5, inner=Inner(mode="slow"))
    cases = {"bad.yaml": ("count: [1\n", r"bad\.yaml: not valid YAML"),
             "empty.yaml": ("", r"empty\.yaml: empty tracker file"),
             "list.yaml": ("- 1\n", r"list\.yaml: must be a mapping, got a list"),
             "key.yaml": ("inner: {rate: 2}\n", r"key\.yaml: inner\.rate: must be in")}
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(ConfigError, match=message):
            load_settings(Outer, tmp_path / name, what="tracker")
    with pytest.raises(ConfigError, match=r"missing\.yaml: no such tracker file"):
        load_settings(Outer, tmp_path / "missing.yaml", what="tracker")


def test_specs_and_schema_come_from_the_same_declaration() -> None:
    specs = {s.name: s for s in setting_specs(Outer)}
    assert set(specs) == {"count", "window_s", "shares"}
    assert specs["count"].default == 3 and specs["count"].gt == 0
    assert specs["window_s"].describe() == "in [0, 10)"
    schema = json.loads(json.dumps(json_schema(Outer)))         # plain JSON
    props = schema["properties"]
    assert props["count"] == {"type": "integer", "default": 3, "exclusiveMinimum": 0}
    assert props["window_s"] == {"type": "number", "default": 1.0, "minimum": 0,
                                 "exclusiveMaximum": 10}
    assert props["names"] == {"type": "array", "items": {"type": "string"}}
    assert props["inner"]["properties"]["mode"] == {"type": "string", "default": "fast",
                                                    "enum": ["fast", "slow"]}
    assert props["inner"]["properties"]["rate"]["description"] == "a share"
    assert schema["additionalProperties"] is False
