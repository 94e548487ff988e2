"""Errors of the i24 message and bag layer; each names the file, topic or field at fault."""

from __future__ import annotations

__all__ = ["BagError", "FieldError", "I24Error", "UnknownTypeError"]


class I24Error(Exception):
    """Base of every error the project raises on bad input (CLIs print it without a traceback)."""


class FieldError(I24Error, ValueError):
    """An array field has the wrong shape, dtype, length or values.

    Attributes:
        field: the offending field, e.g. ``"ImageBoxes.corners"``.
    """

    def __init__(self, field: str, problem: str) -> None:
        super().__init__(f"{field}: {problem}")
        self.field = field


class BagError(I24Error, OSError):
    """A bag path is missing, is not a rosbag2 folder / MCAP file, or is corrupt.

    Attributes:
        path: the file or folder at fault.
    """

    def __init__(self, path: object, problem: str) -> None:
        super().__init__(f"{path}: {problem}")
        self.path = path


class UnknownTypeError(I24Error, KeyError):
    """A message type name is not known to the type store."""

    def __init__(self, msgtype: str, where: str = "") -> None:
        detail = f" (topic {where})" if where else ""
        super().__init__(f"unknown message type {msgtype!r}{detail}")
        self.msgtype = msgtype

    def __str__(self) -> str:  # KeyError would quote the message
        return str(self.args[0])
