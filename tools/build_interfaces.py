"""Build the ament_cmake interface package(s) straight into the virtualenv.

Run with the venv's python: ``.venv/bin/python tools/build_interfaces.py``.

Two steps, both idempotent:

1. The ``*.cmake`` export files that the ``ros-jazzy-*`` wheels install under ``<venv>/share``
   carry the wheel build host's Python and numpy include directories
   (``/opt/python/cp311-cp311/...``); CMake refuses imported targets whose include paths do not
   exist.  We rewrite them to this venv's own paths (see ../shared/ROS_ON_PIP.md, failure 5).
   This has to be redone after any reinstall of the ROS wheels, so it runs on every build.
2. A plain CMake configure / build / install of each interface package with
   ``CMAKE_INSTALL_PREFIX=<venv>``: the generated Python package lands in the venv's
   site-packages, so nothing has to be sourced.  A stamp file holding a hash of the sources
   skips the build when nothing changed.
"""

from __future__ import annotations

import hashlib
import os
import re
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy

__all__ = ["build_package", "fix_exported_include_paths", "main"]

ROOT = Path(__file__).resolve().parents[1]
INTERFACE_PACKAGES = ("i24_msgs",)
_FOREIGN_PY_INCLUDE = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+")
_FOREIGN_NP_INCLUDE = re.compile(
    r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/_core/include"
)


def fix_exported_include_paths(prefix: Path) -> int:
    """Rewrite foreign include paths in ``prefix/share/**/*.cmake``; returns files changed."""
    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    changed = 0
    for path in (prefix / "share").glob("*/cmake/*.cmake"):
        text = path.read_text()
        if "/opt/python/" not in text:
            continue
        new = _FOREIGN_NP_INCLUDE.sub(np_include, text)
        new = _FOREIGN_PY_INCLUDE.sub(py_include, new)
        if new != text:
            path.write_text(new)
            changed += 1
    return changed


def _source_hash(package_dir: Path) -> str:
    digest = hashlib.sha256()
    for path in sorted(package_dir.rglob("*")):
        if path.is_file():
            digest.update(str(path.relative_to(package_dir)).encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


def build_package(name: str, prefix: Path, build_root: Path) -> bool:
    """Configure, build and install one interface package; False if it was up to date."""
    source = ROOT / "src" / name
    stamp = prefix / "share" / name / ".i24_build_stamp"
    wanted = _source_hash(source)
    if stamp.is_file() and stamp.read_text() == wanted:
        return False
    build = build_root / name
    build.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ, AMENT_PREFIX_PATH=str(prefix), CMAKE_PREFIX_PATH=str(prefix))
    env["PATH"] = f"{prefix / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    configure = [
        "cmake", "-S", str(source), "-B", str(build),
        f"-DCMAKE_INSTALL_PREFIX={prefix}", f"-DCMAKE_PREFIX_PATH={prefix}",
        "-DBUILD_TESTING=OFF", f"-DPython3_EXECUTABLE={sys.executable}",
        "-DCMAKE_BUILD_TYPE=Release",
    ]
    jobs = str(os.cpu_count() or 2)
    for cmd in (configure, ["cmake", "--build", str(build), "-j", jobs],
                ["cmake", "--install", str(build)]):
        result = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if result.returncode != 0:
            sys.stderr.write(result.stdout[-6000:] + result.stderr[-6000:])
            raise SystemExit(f"building {name} failed at: {' '.join(cmd[:3])}")
    stamp.write_text(wanted)
    return True


def main() -> int:
    prefix = Path(sys.prefix)
    changed = fix_exported_include_paths(prefix)
    if changed:
        print(f"rewrote foreign include paths in {changed} exported .cmake files")
    for name in INTERFACE_PACKAGES:
        built = build_package(name, prefix, ROOT / "build")
        print(f"{name}: {'built and installed into ' + str(prefix) if built else 'up to date'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
