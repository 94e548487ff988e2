"""Benchmark: detector speed (frames/s at 960 x 540 on CPU for ResNet depths 18, 34, 50, and
the shipped small model at its input size; on CUDA where one is available, frames/s and the
largest batch that fits), median of ``--runs``.

    .venv/bin/python bench/bench_detector.py [--runs 3] [--threads 2]
"""

from __future__ import annotations

import argparse
import statistics
import time

import torch

from i24_detect.checkpoint import load_checkpoint
from i24_detect.model import DetectorConfig, RetinaNet3D
from i24_detect.model_runner import DEFAULT_CHECKPOINT


def _fps(model: torch.nn.Module, size: tuple[int, int], batch: int, runs: int,
         device: str) -> float:
    x = torch.rand(batch, 6, size[1], size[0], device=device)
    rates = []
    with torch.no_grad():
        model(x)  # warm-up
        for _ in range(runs):
            if device != "cpu":
                torch.cuda.synchronize()
            t0 = time.perf_counter()
            model(x)
            if device != "cpu":
                torch.cuda.synchronize()
            rates.append(batch / (time.perf_counter() - t0))
    return statistics.median(rates)


def _largest_batch(model: torch.nn.Module, size: tuple[int, int], device: str) -> int:
    batch, best = 1, 0
    while batch <= 4096:
        try:
            with torch.no_grad():
                model(torch.rand(batch, 6, size[1], size[0], device=device))
            best, batch = batch, batch * 2
        except torch.cuda.OutOfMemoryError:
            break
        finally:
            torch.cuda.empty_cache()
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    devices = ["cpu"] + (["cuda"] if torch.cuda.is_available() else [])
    models = [(f"ResNet-{d} FPN (full width)", RetinaNet3D(DetectorConfig(depth=d)).eval(),
               (960, 540)) for d in (18, 34, 50)]
    if DEFAULT_CHECKPOINT.is_file():
        shipped, size, _ = load_checkpoint(DEFAULT_CHECKPOINT)
        models.append((f"shipped {DEFAULT_CHECKPOINT.name}", shipped, size))
    print(f"torch {torch.__version__}, {args.threads} CPU threads, median of {args.runs} runs")
    for name, model, size in models:
        params = sum(p.numel() for p in model.parameters()) / 1e6
        for device in devices:
            m = model.to(device)
            line = (f"  {name:<32} {params:5.1f} M params  {device:<4} {size[0]}x{size[1]}: "
                    f"batch 1 {_fps(m, size, 1, args.runs, device):6.2f} fps")
            if device == "cuda":
                line += (f", batch 16 {_fps(m, size, 16, args.runs, device):7.1f} fps, largest "
                         f"batch {_largest_batch(m, size, device)}")
            print(line)


if __name__ == "__main__":
    main()
