"""Training speed with and without ``ddpg.flush_denormals``, in one run.

    python benchmarks/denormals.py [--steps 20000] [--window 2000] [--seeds 1]
                                   [--config experiments/example1.toml]

Trains the same config, seed and steps twice — IEEE arithmetic (the default, how the committed
runs were trained) and flush-to-zero inside the updates — and prints, per window of steps, the
env-steps per CPU-second of each and their ratio, then the share of the critic's weights that
are denormal at the end. The critic's L2 weight decay pushes the weights of units that get no
gradient through the denormal range, where x86 multiplies are far slower, so the IEEE run
slows down as training goes on while the flushed one does not: a short benchmark from step 0
(benchmarks/ddpg.py) understates what a 1M-step run costs. CPU time (``time.process_time``)
is the figure to read on a shared machine (one torch thread).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import torch

from ltlcert.config import load_config
from ltlcert.rl.train import train


def run(cfg_path: str, flush: bool, steps: int, window: int, seeds: int
        ) -> tuple[list[float], float]:
    """(env-steps per CPU-s of every window, share of denormal critic weights at the end)."""
    cfg = load_config(cfg_path, {"ddpg.flush_denormals": flush, "ddpg.threads": 1,
                                 "ddpg.checkpoint_every": 0})
    marks: list[float] = []

    def clock(t: int) -> None:
        if t % window == 0:
            marks.append(time.process_time())

    with tempfile.TemporaryDirectory() as d:
        marks.append(time.process_time())
        res = train(cfg, "uniform", steps, 0, d, n_seeds=seeds, callback=clock,
                    progress_every=0)
    w = res.agent.critic.weights
    flat = torch.cat([x.flatten() for x in w])
    tiny = torch.finfo(torch.float32).tiny
    share = float(((flat != 0) & (flat.abs() < tiny)).float().mean())
    return [seeds * window / (b - a) for a, b in zip(marks, marks[1:])], share


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=20_000)
    ap.add_argument("--window", type=int, default=2_000)
    ap.add_argument("--seeds", type=int, default=1)
    ap.add_argument("--config", default="experiments/example1.toml")
    args = ap.parse_args()
    torch.set_num_threads(1)
    ieee, ieee_share = run(args.config, False, args.steps, args.window, args.seeds)
    ftz, ftz_share = run(args.config, True, args.steps, args.window, args.seeds)
    print(f"{args.config}, {args.seeds} seed(s), torch {torch.__version__}, 1 thread; "
          f"env-steps per CPU-second")
    print(f"{'steps':>15} {'IEEE':>9} {'flushed':>9} {'ratio':>7}")
    for i, (a, b) in enumerate(zip(ieee, ftz)):
        lo, hi = i * args.window, (i + 1) * args.window
        print(f"{lo:>7}–{hi:<7} {a:9.1f} {b:9.1f} {b / a:6.2f}x")
    total_a = len(ieee) / sum(1 / r for r in ieee)
    total_b = len(ftz) / sum(1 / r for r in ftz)
    print(f"{'all':>15} {total_a:9.1f} {total_b:9.1f} {total_b / total_a:6.2f}x")
    print(f"denormal critic weights at the end: {ieee_share:.1%} (IEEE), "
          f"{ftz_share:.1%} (flushed)")


if __name__ == "__main__":
    main()
