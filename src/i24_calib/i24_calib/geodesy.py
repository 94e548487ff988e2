"""State plane (Tennessee, EPSG:2274, US survey feet) <-> WGS84 longitude/latitude."""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from pyproj import Transformer

__all__ = ["STATE_PLANE_EPSG", "lonlat_to_state", "state_to_lonlat"]

STATE_PLANE_EPSG = 2274


@lru_cache(maxsize=2)
def _transformer(forward: bool) -> Transformer:
    src, dst = (f"EPSG:{STATE_PLANE_EPSG}", "EPSG:4326")
    if not forward:
        src, dst = dst, src
    return Transformer.from_crs(src, dst, always_xy=True)


def state_to_lonlat(points: np.ndarray) -> np.ndarray:
    """State plane (N, 2) ft -> (N, 2) degrees (longitude, latitude)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    lon, lat = _transformer(True).transform(p[:, 0], p[:, 1])
    return np.stack([lon, lat], axis=1)


def lonlat_to_state(lonlat: np.ndarray) -> np.ndarray:
    """(N, 2) degrees (longitude, latitude) -> state plane (N, 2) ft."""
    q = np.asarray(lonlat, dtype=np.float64).reshape(-1, 2)
    x, y = _transformer(False).transform(q[:, 0], q[:, 1])
    return np.stack([x, y], axis=1)
