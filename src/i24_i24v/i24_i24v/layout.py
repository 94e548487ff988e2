"""Where each part of an I-24 Video release lies (``../shared/I24V_FORMATS.md``), and the
strict parsing of its file names.

::

    RELEASE/video/PXXCXX_<offset ns>.mkv
    RELEASE/annotations/hg/{reference,static,dynamic}/{H,P}_PXXCXX_{EB,WB}.npy
    RELEASE/annotations/final_detections.npy      [n, 8] float
    RELEASE/annotations/final_gps.csv, final_manual.csv
    RELEASE/annotations/final_redactions.cpkl
    RELEASE/annotations/track/<run>_results.cpkl, track/GPS.cpkl
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from i24_msgs_py.errors import I24Error

__all__ = ["HG_KINDS", "PARTS", "Release", "parse_side_file", "side_file"]

#: Parts an import can select (``--only``).
PARTS = ("homographies", "detections", "gps", "manual", "tracks", "redactions")
HG_KINDS = ("reference", "static", "dynamic")
_SIDE_FILE = re.compile(r"^(H|P)_(P\d{2}C\d{2})_(EB|WB)\.npy$")


def parse_side_file(path: str | Path) -> tuple[str, str, int]:
    """``H_P08C01_EB.npy`` -> ``("H", "P08C01", +1)``; anything else is an error naming it."""
    name = Path(path).name
    match = _SIDE_FILE.match(name)
    if not match:
        raise I24Error(f"{path}: not a release homography file name "
                       "({H,P}_PXXCXX_{EB,WB}.npy)")
    return match.group(1), match.group(2), 1 if match.group(3) == "EB" else -1


def side_file(kind: str, camera_id: str, direction: int) -> str:
    """The file name of one matrix: ``side_file("H", "P08C01", -1)`` -> ``H_P08C01_WB.npy``."""
    return f"{kind}_{camera_id}_{'EB' if direction > 0 else 'WB'}.npy"


@dataclass(frozen=True)
class Release:
    """Paths of the parts of a release folder (the root, or its ``annotations/`` itself)."""

    root: Path

    @classmethod
    def open(cls, path: str | Path) -> Release:
        root = Path(path)
        if not root.is_dir():
            raise I24Error(f"{root}: no such release folder")
        if not (root / "annotations").is_dir() and (root / "hg").is_dir():
            root = root.parent if root.name == "annotations" else root
        return cls(root)

    @property
    def annotations(self) -> Path:
        sub = self.root / "annotations"
        return sub if sub.is_dir() else self.root

    def hg(self, kind: str) -> Path:
        return self.annotations / "hg" / kind

    @property
    def detections(self) -> Path:
        return self.annotations / "final_detections.npy"

    @property
    def gps_csv(self) -> Path:
        return self.annotations / "final_gps.csv"

    @property
    def gps_pickle(self) -> Path:
        return self.annotations / "track" / "GPS.cpkl"

    @property
    def manual_csv(self) -> Path:
        return self.annotations / "final_manual.csv"

    @property
    def redactions(self) -> Path:
        return self.annotations / "final_redactions.cpkl"

    @property
    def results(self) -> list[Path]:
        return sorted((self.annotations / "track").glob("*_results.cpkl"))

    @property
    def video(self) -> Path:
        return self.root / "video"

    def missing(self, part: str) -> str | None:
        """Why ``part`` cannot be imported (its files are absent), or None."""
        paths = {
            "homographies": [self.hg("reference")],
            "detections": [self.detections],
            "gps": [self.gps_csv, self.gps_pickle],
            "manual": [self.manual_csv],
            "tracks": self.results or [self.annotations / "track" / "<run>_results.cpkl"],
            "redactions": [self.redactions],
        }[part]
        if any(p.exists() for p in paths):
            return None
        return "missing " + " and ".join(str(p) for p in paths)
