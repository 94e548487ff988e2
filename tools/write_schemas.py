"""Write each node's parameter file and JSON schema from their settings declarations.

    .venv/bin/python tools/write_schemas.py                    # rewrite them
    .venv/bin/python tools/write_schemas.py --check            # exit 1 if a file is stale
    .venv/bin/python tools/write_schemas.py --check i24_calib  # one package's (the tests)

Per node, ``src/<package>/config/<node>.param.yaml`` and
``src/<package>/schema/<node>.schema.json`` from the node's ROS-free parameters module
(its ``parameter_file()`` and ``parameter_schema()``): see :data:`NODES`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]

#: (package, node name, program, parameters module)
NODES = [
    ("i24_track", "tracker", "i24-tracker", "i24_track.tracker_params"),
    ("i24_track", "track_merger", "i24-track-merger", "i24_track.merger_params"),
    ("i24_track", "roadway_projector", "i24-roadway-projector", "i24_track.projector_params"),
    ("i24_calib", "homography_server", "i24-homography-server", "i24_calib.server_params"),
    ("i24_calib", "homography_estimator", "i24-homography-estimator",
     "i24_calib.estimator_params"),
    ("i24_detect", "detector", "i24-detector", "i24_detect.detector_params"),
    ("i24_i24v", "video_source", "i24-video-source", "i24_i24v.video_source_params"),
    ("i24_redact", "redactor", "i24-redactor", "i24_redact.redactor_params"),
    ("i24_web", "web", "i24-web", "i24_web.web_params"),
    ("i24_web", "foxglove", "i24-foxglove", "i24_web.foxglove_params"),
]
#: what a node's header says beyond the common part
NOTES = {
    "tracker": ("# Any field of the preset's tracker config is a parameter too, config.<field>\n"
                "# (e.g. config: {max_age_s: 3.0} here, or -p config.max_age_s:=3.0).\n"),
    "detector": ("# checkpoint (default: the model shipped in i24_detect/models) and the other\n"
                 "# model parameters are read in mode: model only.\n"),
}


def header(node: str, prog: str, module: str) -> str:
    """The comment at the top of a parameter file."""
    return (f"# Defaults of {prog} (written by tools/write_schemas.py from\n"
            f"# {module}; schema: ../schema/{node}.schema.json).  Load with\n"
            f"#   {prog} --ros-args --params-file config/{node}.param.yaml\n"
            + NOTES.get(node, ""))


def outputs(packages: list[str] | None = None) -> dict[Path, str]:
    """Each generated file (of ``packages``, default all) and its text."""
    files = {}
    for package, node, prog, name in NODES:
        if packages and package not in packages:
            continue
        module = importlib.import_module(name)
        folder = ROOT / "src" / package
        params = yaml.safe_dump(module.parameter_file(), sort_keys=False)
        files[folder / "config" / f"{node}.param.yaml"] = header(node, prog, name) + params
        files[folder / "schema" / f"{node}.schema.json"] = \
            json.dumps(module.parameter_schema(), indent=2) + "\n"
    return files


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only compare")
    parser.add_argument("packages", nargs="*", help="only these packages' nodes "
                        f"(default: all: {', '.join(sorted({n[0] for n in NODES}))})")
    args = parser.parse_args()
    unknown = sorted(set(args.packages) - {n[0] for n in NODES})
    if unknown:
        parser.error(f"no nodes in package {', '.join(unknown)}")
    files = outputs(args.packages)
    stale = [path for path, text in files.items()
             if not path.is_file() or path.read_text() != text]
    if args.check:
        for path in stale:
            print(f"{path.relative_to(ROOT)}: stale; run tools/write_schemas.py", file=sys.stderr)
        return 1 if stale else 0
    for path, text in files.items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
