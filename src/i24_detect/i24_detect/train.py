"""Training the detector (``i24-train``): time-budgeted AdamW on simulated frames, with
mirror and brightness augmentation, checkpoints in the safe format.

    i24-train BAG [BAG ...] --out MODEL.pt [--minutes 60] [--depth 18] [--width 0.5]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from i24_detect.anchors import make_anchors
from i24_detect.checkpoint import save_checkpoint
from i24_detect.dataset import Sample, flip, samples_from_bag
from i24_detect.inference import to_tensor
from i24_detect.loss import detection_loss
from i24_detect.model import DetectorConfig, RetinaNet3D
from i24_msgs_py.cli import run_cli
from i24_msgs_py.cli_args import number
from i24_msgs_py.errors import I24Error

__all__ = ["TrainConfig", "main", "train"]


@dataclass(frozen=True)
class TrainConfig:
    """minutes: wall-clock budget; max_steps: stop earlier (0 = none); batch: images per
    step; lr: peak AdamW rate (warm-up, then cosine to 10 % over the budget); threads: torch
    CPU threads; seed: sampling and initialization."""

    minutes: float = 60.0
    max_steps: int = 0
    batch: int = 4
    lr: float = 1e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 50
    threads: int = 2
    seed: int = 0
    checkpoint_every_s: float = 300.0

    def __post_init__(self) -> None:
        if not self.minutes > 0 or self.batch < 1 or not self.lr > 0 or self.threads < 1:
            raise I24Error("training: need minutes > 0, batch >= 1, lr > 0, threads >= 1")


def _augment(sample: Sample, rng: np.random.Generator) -> Sample:
    if rng.random() < 0.5:
        sample = flip(sample)
    gain = rng.uniform(0.75, 1.25)
    img = np.clip(sample.image.astype(np.float32) * gain, 0, 255).astype(np.uint8)
    return Sample(sample.camera_id, sample.stamp_ns, img, sample.corners, sample.classes,
                  sample.vps, sample.scale)


def train(samples: Sequence[Sample], model_config: DetectorConfig, config: TrainConfig,
          out: str | Path, progress: bool = True) -> dict[str, float]:
    """Train a new model on ``samples`` (all one input size); write it to ``out``."""
    if not samples:
        raise I24Error("training: no samples")
    torch.manual_seed(config.seed)
    torch.set_num_threads(config.threads)
    rng = np.random.default_rng(config.seed)
    h, w = samples[0].image.shape[:2]
    model = RetinaNet3D(model_config)
    anchors = make_anchors(model_config, model.level_shapes(h, w))
    opt = torch.optim.AdamW(model.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    budget = config.minutes * 60.0
    start = last_save = time.monotonic()
    step, history = 0, []
    bar = tqdm(desc="training", unit="step", disable=not progress)
    model.train()
    while True:
        elapsed = time.monotonic() - start
        if elapsed >= budget or (config.max_steps and step >= config.max_steps):
            break
        batch = [_augment(samples[i], rng) for i in rng.integers(0, len(samples), config.batch)]
        frac = min(elapsed / budget, 1.0)
        lr = config.lr * min(1.0, (step + 1) / config.warmup_steps) * (
            0.1 + 0.45 * (1 + math.cos(math.pi * frac)))
        for g in opt.param_groups:
            g["lr"] = lr
        logits, reg = model(to_tensor(np.stack([s.image for s in batch])))
        terms = detection_loss(
            logits, reg, anchors,
            [(torch.from_numpy(s.corners), torch.from_numpy(s.classes)) for s in batch],
            [None if s.vps is None else torch.from_numpy(s.vps).float() for s in batch])
        opt.zero_grad()
        terms.total.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), 10.0)
        opt.step()
        step += 1
        history.append(terms.items())
        bar.update(1)
        bar.set_postfix(loss=f"{terms.items()['total']:.3f}", lr=f"{lr:.1e}")
        if time.monotonic() - last_save > config.checkpoint_every_s:
            save_checkpoint(out, model, (w, h), {"steps": step})
            last_save = time.monotonic()
    bar.close()
    recent = history[-50:]
    summary = {k: float(np.mean([r[k] for r in recent])) for k in recent[0]} if recent else {}
    summary |= {"steps": step, "minutes": (time.monotonic() - start) / 60.0,
                "samples": len(samples)}
    save_checkpoint(out, model.eval(), (w, h), summary)
    return summary


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="i24-train", description=__doc__.split("\n\n")[0])
    p.add_argument("bags", nargs="+", type=Path, help="i24_sim bags with rendered frames")
    p.add_argument("--out", type=Path, required=True, help="checkpoint file to write")
    p.add_argument("--minutes", type=number(lo=0, lo_open=True), default=60.0)
    p.add_argument("--max-steps", type=number(int, lo=0), default=0)
    p.add_argument("--batch", type=number(int, lo=1), default=4)
    p.add_argument("--lr", type=number(lo=0, lo_open=True, hi=1), default=1e-3)
    p.add_argument("--threads", type=number(int, lo=1, hi=256), default=2)
    p.add_argument("--seed", type=number(int, lo=0), default=0)
    p.add_argument("--depth", type=int, default=18, choices=(18, 34, 50))
    p.add_argument("--width", type=number(lo=0, lo_open=True, hi=4), default=0.5,
                   help="ResNet channel multiplier")
    p.add_argument("--fpn-channels", type=number(int, lo=8, hi=1024), default=64)
    p.add_argument("--head-convs", type=number(int, lo=0, hi=8), default=2)
    p.add_argument("--size", type=number(int, lo=32, hi=8192), nargs=2, default=(480, 270),
                   metavar=("W", "H"), help="network input size (frames are resized to it)")
    p.add_argument("--every", type=number(int, lo=1), default=3,
                   help="use every n-th frame per camera")
    p.add_argument("--quiet", action="store_true")
    return p


#: anchor sizes for the default 480 x 270 input (vehicles of ~8 to ~150 px)
SMALL_ANCHORS = (12.0, 24.0, 48.0, 96.0, 192.0)


def _main(argv: Sequence[str] | None) -> int:
    args = _parser().parse_args(argv)
    model_config = DetectorConfig(depth=args.depth, width=args.width,
                                  fpn_channels=args.fpn_channels, head_convs=args.head_convs,
                                  anchor_sizes=SMALL_ANCHORS)
    config = TrainConfig(minutes=args.minutes, max_steps=args.max_steps, batch=args.batch,
                         lr=args.lr, threads=args.threads, seed=args.seed)
    samples: list[Sample] = []
    for bag in args.bags:
        samples += samples_from_bag(bag, tuple(args.size), args.every, progress=not args.quiet)
    print(f"i24-train: {len(samples)} frames, "
          f"{sum(len(s.classes) for s in samples)} boxes from {len(args.bags)} bags")
    summary = train(samples, model_config, config, args.out, progress=not args.quiet)
    size_mb = args.out.stat().st_size / 1e6
    print(f"i24-train: {summary['steps']} steps in {summary['minutes']:.1f} min, final loss "
          f"{summary.get('total', float('nan')):.3f}; wrote {args.out} ({size_mb:.1f} MB)")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``i24-train``."""
    return run_cli("i24-train", _main, argv)


if __name__ == "__main__":
    sys.exit(main())
