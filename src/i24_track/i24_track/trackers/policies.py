"""Association as registered policies (norfair's distance registry is the model): a tracker
preset names its cost (``metric``), its solver (``solver``) and its cascade of stages
(``association``), and each name is looked up here.

- :data:`COSTS`: ``(tracks, boxes, config, speed, lag_s) -> (i, j, cost)``, the gated
  candidate pairs of track rows ``i`` and box rows ``j`` (:class:`CostFn`); built in:
  ``l2`` (footprint-centre distance, ft) and ``iou`` (1 - bird's-eye IoU).
- :data:`SOLVERS`: ``(i, j, cost, n_rows, n_cols) -> (rows, cols)`` (:class:`SolverFn`);
  built in: ``hungarian`` and ``greedy``.
- :data:`CASCADES`: classes of :class:`~i24_track.trackers.cascades.Cascade` (the stages
  of a step and the birth rule); built in: ``single``, ``byte``
  (:mod:`~i24_track.trackers.cascades`) and ``oracle`` (:mod:`~i24_track.trackers.oracle`).

A new policy is one call, e.g. ``COSTS.register("center_x", my_cost)`` (or as a decorator,
``@COSTS.register("center_x")``); a preset then names it (``metric: center_x``).  An
unknown name raises :class:`UnknownPolicyError` listing the registered ones.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Generic, Protocol, TypeVar, overload

import numpy as np

from i24_msgs_py.errors import ConfigError, I24Error
from i24_track.assignment import greedy_assignment, sparse_assignment
from i24_track.trackers.births import Footprints
from i24_track.trackers.gating import Pairs, iou_costs, l2_costs

if TYPE_CHECKING:
    from i24_track.trackers.config import TrackerConfig

__all__ = ["CASCADES", "COSTS", "SOLVERS", "CostFn", "Registry", "SolverFn",
           "UnknownPolicyError"]

P = TypeVar("P")


class UnknownPolicyError(ConfigError):
    """A policy name that is not registered (the message lists the registered ones).

    Attributes:
        kind: the registry (``metric``, ``solver``, ``association``).  name: the bad name.
    """

    def __init__(self, kind: str, name: object, known: tuple[str, ...], where: str = ""
                 ) -> None:
        super().__init__(f"{where}{kind} must be one of {', '.join(known)}, got {name!r}")
        self.kind, self.name = kind, name


class CostFn(Protocol):
    """A cost policy: gated pairs of N tracks and M boxes and their costs (lower is better).

    Args:
        tracks, boxes: :data:`~i24_track.trackers.births.Footprints` (ft) of each side, the
            tracks predicted to the step's stamp.
        config: the tracker's configuration (its gates: ``max_distance_ft``, ``min_iou``).
        speed: (N,) tracks' signed speed along x (ft/s); lag_s: (M,) boxes' age (s, >= 0)
            before the step's stamp (compare a box with the track moved back by speed * lag).
    Returns:
        (i, j, cost), each (K,): track rows, box rows, float64 costs, in any order.
    """

    def __call__(self, tracks: Footprints, boxes: Footprints, config: TrackerConfig,
                 speed: np.ndarray | None, lag_s: np.ndarray | None) -> Pairs: ...


class SolverFn(Protocol):
    """A solver policy: a one-to-one matching of the pairs ``(i[k], j[k])`` of ``cost[k]``
    between ``n_rows`` tracks and ``n_cols`` boxes; returns (rows, cols), each (K,) int64."""

    def __call__(self, i: np.ndarray, j: np.ndarray, cost: np.ndarray, n_rows: int,
                 n_cols: int) -> tuple[np.ndarray, np.ndarray]: ...


class Registry(Generic[P]):
    """Policies by name; ``kind`` names the config field that picks one."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._items: dict[str, P] = {}

    @overload
    def register(self, name: str) -> Callable[[P], P]: ...
    @overload
    def register(self, name: str, policy: P, *, replace: bool = False) -> P: ...

    def register(self, name: str, policy: Any = None, *, replace: bool = False) -> Any:
        """Register ``policy`` as ``name`` (returned); without ``policy``, a decorator.
        A name already taken is an error unless ``replace``."""
        if policy is None:
            return lambda p: self.register(name, p, replace=replace)
        if not isinstance(name, str) or not name:
            raise I24Error(f"{self.kind} policy: the name must be a non-empty string")
        if name in self._items and not replace:
            raise I24Error(f"{self.kind} policy {name!r} is already registered")
        self._items[name] = policy
        return policy

    def unregister(self, name: str) -> None:
        """Remove ``name`` (an unknown one is an error)."""
        self.get(name)
        del self._items[name]

    def get(self, name: str, where: str = "") -> P:
        """The policy ``name``; ``where`` prefixes the error (e.g. ``"tracker sort: "``)."""
        try:
            return self._items[name]
        except (KeyError, TypeError):
            raise UnknownPolicyError(self.kind, name, self.names(), where) from None

    def names(self) -> tuple[str, ...]:
        """The registered names, sorted."""
        return tuple(sorted(self._items))

    def __contains__(self, name: object) -> bool:
        return name in self._items


COSTS: Registry[CostFn] = Registry("metric")
SOLVERS: Registry[SolverFn] = Registry("solver")
CASCADES: Registry[Any] = Registry("association")   # Cascade classes (cascades.py)


@COSTS.register("l2")
def l2_cost(tracks: Footprints, boxes: Footprints, config: TrackerConfig,
            speed: np.ndarray | None, lag_s: np.ndarray | None) -> Pairs:
    """Footprint-centre distance (ft), gate ``config.max_distance_ft``."""
    return l2_costs(tracks, boxes, config.max_distance_ft, speed, lag_s)


@COSTS.register("iou")
def iou_cost(tracks: Footprints, boxes: Footprints, config: TrackerConfig,
             speed: np.ndarray | None, lag_s: np.ndarray | None) -> Pairs:
    """1 - bird's-eye IoU, gate IoU >= ``config.min_iou``."""
    return iou_costs(tracks, boxes, config.min_iou, speed, lag_s)


@SOLVERS.register("hungarian")
def hungarian(i: np.ndarray, j: np.ndarray, cost: np.ndarray, n_rows: int, n_cols: int
              ) -> tuple[np.ndarray, np.ndarray]:
    """Minimum total cost with the most pairs, per connected component."""
    return sparse_assignment(i, j, cost, n_rows, n_cols, "hungarian")


@SOLVERS.register("greedy")
def greedy(i: np.ndarray, j: np.ndarray, cost: np.ndarray, n_rows: int, n_cols: int
           ) -> tuple[np.ndarray, np.ndarray]:
    """Cheapest pair first (IOUT, KIOU)."""
    return greedy_assignment(i, j, cost)
