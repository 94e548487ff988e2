"""Errors the project raises on bad input; each names the file, key, topic or field at fault.

Every class is an :class:`I24Error` (``run_cli`` prints it as one line and exits 2) and keeps
the builtin base its callers catch: ``ValueError`` for bad values, ``OSError`` for bags,
``KeyError`` for unknown names.  Messages follow rosbags' reader errors:
``calibration.json: sides.P01C01_EB.h: expected 3x3, got 2x3``.
"""

from __future__ import annotations

__all__ = ["BagError", "CalibrationError", "ConfigError", "FieldError", "I24Error",
           "UnknownNameError", "UnknownTypeError", "located"]


class I24Error(Exception):
    """Base of every error the project raises on bad input (CLIs print it without a traceback)."""


def located(problem: str, path: object = None, key: str = "") -> str:
    """``path: key: problem``, leaving out what is not given."""
    return ": ".join([*(str(p) for p in (path, key) if p not in (None, "")), problem])


class FieldError(I24Error, ValueError):
    """An array field has the wrong shape, dtype, length or values.

    Attributes:
        field: the offending field, e.g. ``"ImageBoxes.corners"``.
    """

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field


class ConfigError(I24Error, ValueError):
    """A setting, parameter, option or config file value is invalid.

    ``ConfigError("must be > 0, got -1", path="run.yaml", key="road.poles")`` reads
    ``run.yaml: road.poles: must be > 0, got -1``; a bare message is used as it is.

    Attributes:
        path: the file at fault, if any.  key: the dotted key or option, if known.
    """

    def __init__(self, problem: str, *, path: object = None, key: str = "") -> None:
        super().__init__(located(problem, path, key))
        self.path = path
        self.key = key


class CalibrationError(I24Error, ValueError):
    """A calibration folder or file is missing, malformed or cannot be fitted.

    ``CalibrationError("expected 3x3, got 2x3", path=".../calibration.json",
    key="sides.P01C01_EB.h")``; a bare message is used as it is.

    Attributes:
        path: the file or folder at fault, if any.  key: the entry within it, if known.
    """

    def __init__(self, problem: str, *, path: object = None, key: str = "") -> None:
        super().__init__(located(problem, path, key))
        self.path = path
        self.key = key


class BagError(I24Error, OSError):
    """A bag path is missing, is not a rosbag2 folder / MCAP file, or is corrupt.

    Attributes:
        path: the file or folder at fault.
    """

    def __init__(self, path: object, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = path


class UnknownNameError(I24Error, KeyError):
    """A name (vehicle class, ...) is not one of the known ones; the message lists them."""

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0]) if self.args else ""


class UnknownTypeError(UnknownNameError):
    """A message type name is not known to the type store."""

    def __init__(self, msgtype: str, where: str = "") -> None:
        detail = f" (topic {where})" if where else ""
        super().__init__(f"unknown message type {msgtype!r}{detail}")
        self.msgtype = msgtype
