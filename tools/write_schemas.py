"""Write each node's parameter file and JSON schema from their settings declarations.

    .venv/bin/python tools/write_schemas.py          # rewrite them
    .venv/bin/python tools/write_schemas.py --check  # exit 1 if a file is stale (the tests)

Today: ``i24-tracker``'s ``src/i24_track/config/tracker.param.yaml`` and
``src/i24_track/schema/tracker.schema.json`` (:mod:`i24_track.tracker_params`).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

from i24_track.tracker_params import parameter_file, parameter_schema

ROOT = Path(__file__).resolve().parents[1]
HEADER = ("# Defaults of i24-tracker (written by tools/write_schemas.py from\n"
          "# i24_track.tracker_params; schema: ../schema/tracker.schema.json).  Load with\n"
          "#   i24-tracker --ros-args --params-file config/tracker.param.yaml\n"
          "# Any field of the preset's tracker config is a parameter too, config.<field>\n"
          "# (e.g. config: {max_age_s: 3.0} here, or -p config.max_age_s:=3.0).\n")


def outputs() -> dict[Path, str]:
    """Each generated file and its text."""
    package = ROOT / "src" / "i24_track"
    params = yaml.safe_dump(parameter_file(), sort_keys=False)
    return {package / "config" / "tracker.param.yaml": HEADER + params,
            package / "schema" / "tracker.schema.json":
                json.dumps(parameter_schema(), indent=2) + "\n"}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only compare")
    args = parser.parse_args()
    stale = [path for path, text in outputs().items()
             if not path.is_file() or path.read_text() != text]
    if args.check:
        for path in stale:
            print(f"{path.relative_to(ROOT)}: stale; run tools/write_schemas.py", file=sys.stderr)
        return 1 if stale else 0
    for path, text in outputs().items():
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        print(f"wrote {path.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
