"""The constant-yellow-line correction (seed, App. 1.6): roadway y is shifted so that each
direction's yellow line sits at exactly +-Y = +-12 ft, using a lookup table gamma_d(x) of the
distance from the median to the yellow line of direction d, sampled every 5 ft of x.

Outside the yellow lines (where vehicles are) the shift is the seed's constant one; inside
the median strip it is linear, so that the map stays continuous and one-to-one even where
gamma_d > Y (the real I-24 table reaches 12.003 ft)::

    |y_raw| >= gamma_d:  y = y_raw + d (Y - gamma_d(x))        d = sign(y_raw)
    |y_raw| <  gamma_d:  y = y_raw * Y / gamma_d(x)

Beyond the table's x range the edge values hold (constant extrapolation).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from i24_msgs_py.errors import CalibrationError

__all__ = ["YELLOW_LINE_Y", "YellowLineOffsets"]

#: Where the yellow lines sit in corrected roadway coordinates (ft).
YELLOW_LINE_Y = 12.0


@dataclass(frozen=True, eq=False)
class YellowLineOffsets:
    """gamma_EB(x) and gamma_WB(x): unsigned median-to-yellow-line distances (ft).

    Attributes:
        x0: roadway x of the first entry (ft).  step: table spacing (ft, the seed's 5 ft).
        gamma_eb, gamma_wb: (M,) float64 distances (ft, > 0).
        target: the corrected yellow-line offset Y (ft).
    """

    x0: float
    step: float
    gamma_eb: np.ndarray
    gamma_wb: np.ndarray
    target: float = YELLOW_LINE_Y

    def __post_init__(self) -> None:
        eb = np.array(self.gamma_eb, dtype=np.float64)
        wb = np.array(self.gamma_wb, dtype=np.float64)
        if eb.ndim != 1 or eb.shape != wb.shape or eb.size < 1:
            raise CalibrationError("YellowLineOffsets: gamma_eb and gamma_wb must be (M,) alike")
        if not (np.isfinite(eb).all() and np.isfinite(wb).all() and (eb > 0).all()
                and (wb > 0).all()):
            raise CalibrationError("YellowLineOffsets: gammas must be finite and positive")
        if not self.step > 0:
            raise CalibrationError(f"YellowLineOffsets: step must be > 0, got {self.step}")
        object.__setattr__(self, "gamma_eb", eb)
        object.__setattr__(self, "gamma_wb", wb)

    @property
    def x(self) -> np.ndarray:
        """(M,) roadway x of the table entries."""
        return self.x0 + self.step * np.arange(self.gamma_eb.size)

    def gamma(self, x: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """gamma_d(x) for each (x, d): linear interpolation in the table (ft)."""
        table = self._table
        s = np.clip((np.asarray(x, dtype=np.float64) - self.x0) / self.step, 0,
                    table.shape[1] - 1)
        i = np.minimum(np.nan_to_num(s).astype(np.int64), table.shape[1] - 2)  # NaN x: NaN out
        row = (np.asarray(direction) <= 0).astype(np.int64)  # 0: EB, 1: WB
        lo, hi = table[row, i], table[row, i + 1]
        return lo + (s - i) * (hi - lo)

    @cached_property
    def _table(self) -> np.ndarray:
        """(2, max(M, 2)) rows EB, WB (a one-entry table is repeated)."""
        table = np.stack([self.gamma_eb, self.gamma_wb])
        return table if table.shape[1] > 1 else np.repeat(table, 2, axis=1)

    def to_corrected(self, x: np.ndarray, y_raw: np.ndarray) -> np.ndarray:
        """Corrected y (ft) from the distance to the median y_raw (ft)."""
        d = np.where(y_raw >= 0, 1.0, -1.0)
        gamma = self.gamma(x, d)
        return np.where(np.abs(y_raw) >= gamma, y_raw + d * (self.target - gamma),
                        y_raw * (self.target / gamma))

    def to_raw(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """y_raw (ft) from corrected y (ft): the inverse of :meth:`to_corrected`."""
        d = np.where(y >= 0, 1.0, -1.0)
        gamma = self.gamma(x, d)
        return np.where(np.abs(y) >= self.target, y - d * (self.target - gamma),
                        y * (gamma / self.target))
