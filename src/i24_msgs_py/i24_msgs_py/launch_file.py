"""Launch files of the i24 graph: a YAML close to ROS 2's launch YAML (ROS-free parsing).

    launch:
      - arg: {name: bag, default: bags/default}
      - node:
          exec: i24-detector            # a console script of the workspace
          name: detector_$(var camera)  # the ROS node name
          for_each: camera              # one node per entry of the list arg `camera`
          param:
            - {name: camera_id, value: $(var camera)}
          respawn: false
          args: []                      # extra command line arguments (non-ROS)

``$(var NAME)`` substitutes an arg; ``name:=value`` on the command line overrides args
(lists as YAML, e.g. ``camera:=[P01C01,P01C02]``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from i24_msgs_py.errors import ConfigError
from i24_msgs_py.settings import yaml_problem

__all__ = ["NodeSpec", "load_launch_file"]

_VAR = re.compile(r"\$\(var ([A-Za-z_][A-Za-z0-9_]*)\)")
_NODE_KEYS = {"exec", "name", "param", "respawn", "respawn_delay", "for_each", "args"}


@dataclass(frozen=True)
class NodeSpec:
    """One process to start."""

    executable: str
    name: str
    parameters: dict[str, Any] = field(default_factory=dict)
    respawn: bool = False
    respawn_delay: float = 1.0
    args: tuple[str, ...] = ()

    def command(self, bin_dir: Path) -> list[str]:
        """argv: the executable, its args, then ``--ros-args`` with the node name and params."""
        cmd = [str(bin_dir / self.executable), *self.args, "--ros-args", "-r",
               f"__node:={self.name}"]
        for key, value in self.parameters.items():
            cmd += ["-p", f"{key}:={_ros_value(value)}"]
        return cmd


def _ros_value(value: Any, in_list: bool = False) -> str:
    """A parameter value as rcl reads ``-p name:=VALUE`` (YAML): strings in a list, and
    strings with YAML's flow characters, single-quoted."""
    if isinstance(value, list):
        return "[" + ",".join(_ros_value(v, in_list=True) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str) and (in_list or any(c in value for c in ":[]{},#")):
        return "'" + value.replace("'", "''") + "'"
    return str(value)


def _substitute(value: Any, args: dict[str, Any], where: str) -> Any:
    if isinstance(value, list):
        return [_substitute(v, args, where) for v in value]
    if not isinstance(value, str):
        return value
    whole = _VAR.fullmatch(value)
    if whole:
        if whole.group(1) not in args:
            raise ConfigError(f"{where}: unknown arg {whole.group(1)!r}")
        return args[whole.group(1)]

    def repl(m: re.Match[str]) -> str:
        if m.group(1) not in args:
            raise ConfigError(f"{where}: unknown arg {m.group(1)!r}")
        return str(args[m.group(1)])

    return _VAR.sub(repl, value)


def _override(name: str, text: str) -> Any:
    """A ``name:=text`` override's value, read as YAML."""
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{name}:={text}: not valid YAML ({yaml_problem(exc)})") from None


def load_launch_file(path: str | Path, overrides: dict[str, str] | None = None
                     ) -> list[NodeSpec]:
    """Parse a launch file into the processes to start."""
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such launch file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read the launch file ({exc})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML ({yaml_problem(exc)})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("launch"), list):
        raise ConfigError(f"{path}: needs a top-level 'launch' list")
    args: dict[str, Any] = {}
    given = {k: _override(k, v) for k, v in (overrides or {}).items()}
    specs: list[NodeSpec] = []
    for k, entry in enumerate(doc["launch"]):
        where = f"{path}: launch[{k}]"
        if not isinstance(entry, dict) or len(entry) != 1:
            raise ConfigError(f"{where}: each entry is one 'arg' or 'node' mapping")
        kind, body = next(iter(entry.items()))
        if kind == "arg":
            args[body["name"]] = given.get(body["name"], body.get("default"))
            if args[body["name"]] is None:
                raise ConfigError(f"{where}: arg {body['name']!r} has no value (give "
                               f"{body['name']}:=VALUE)")
        elif kind == "node":
            specs += _node_specs(body, args, where)
        else:
            raise ConfigError(f"{where}: unknown entry {kind!r} (arg or node)")
    unknown = set(given) - set(args)
    if unknown:
        raise ConfigError(f"{path}: no arg named {', '.join(sorted(unknown))}")
    return specs


def _node_specs(body: dict[str, Any], args: dict[str, Any], where: str) -> list[NodeSpec]:
    unknown = set(body) - _NODE_KEYS
    if unknown:
        raise ConfigError(f"{where}: unknown node key(s) {', '.join(sorted(unknown))}")
    if "exec" not in body:
        raise ConfigError(f"{where}: node needs 'exec'")
    loop_var = body.get("for_each")
    values: Any = [None]
    if loop_var is not None:
        values = args.get(loop_var)
        if not isinstance(values, list):
            raise ConfigError(f"{where}: for_each {loop_var!r} needs a list arg")
    out = []
    for v in values:
        scope = dict(args) if loop_var is None else {**args, loop_var: v}
        params = {p["name"]: _substitute(p["value"], scope, where)
                  for p in body.get("param", [])}
        out.append(NodeSpec(
            executable=body["exec"],
            name=_substitute(body.get("name", body["exec"].replace("-", "_")), scope, where),
            parameters=params, respawn=bool(body.get("respawn", False)),
            respawn_delay=float(body.get("respawn_delay", 1.0)),
            args=tuple(str(_substitute(a, scope, where)) for a in body.get("args", []))))
    return out
