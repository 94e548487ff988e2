"""Checkpoints in a safe format: one ``torch.save`` file of plain data -- the architecture as
a dict of numbers and the state_dict's tensors -- read back with ``weights_only=True`` (no
pickled code is ever executed)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import torch

from i24_detect.model import DetectorConfig, RetinaNet3D
from i24_msgs_py.errors import I24Error

__all__ = ["FORMAT", "load_checkpoint", "save_checkpoint"]

FORMAT = "i24-retinanet3d-v1"


def save_checkpoint(path: str | Path, model: RetinaNet3D, input_size: tuple[int, int],
                    extra: dict[str, Any] | None = None) -> None:
    """Write ``model`` with its config and input size (w, h); ``extra``: numbers / strings."""
    cfg = {k: list(v) if isinstance(v, tuple) else v
           for k, v in dataclasses.asdict(model.config).items()}
    torch.save({"format": FORMAT, "config": cfg, "input_size": list(input_size),
                "extra": extra or {}, "state_dict": model.state_dict()}, Path(path))


def load_checkpoint(path: str | Path, device: str = "cpu"
                    ) -> tuple[RetinaNet3D, tuple[int, int], dict[str, Any]]:
    """(model in eval mode, input size (w, h), extra) from a checkpoint; clear errors for a
    missing, corrupt or mismatched file."""
    path = Path(path)
    if not path.is_file():
        raise I24Error(f"{path}: no such checkpoint")
    try:
        doc = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # torch raises assorted errors on a corrupt file
        raise I24Error(f"{path}: not a readable checkpoint ({type(exc).__name__}: "
                       f"{str(exc)[:120]})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise I24Error(f"{path}: not an {FORMAT} checkpoint")
    try:
        values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v
                                  for k, v in doc["config"].items()}
        cfg = DetectorConfig(**values)
        model = RetinaNet3D(cfg)
        model.load_state_dict(doc["state_dict"])
    except (TypeError, RuntimeError, KeyError) as exc:
        raise I24Error(f"{path}: checkpoint does not match the model ({str(exc)[:160]})"
                       ) from None
    w, h = doc["input_size"]
    return model.to(device).eval(), (int(w), int(h)), dict(doc.get("extra", {}))
