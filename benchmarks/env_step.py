"""Environment steps per second of the batched ``ProductEnv.step``, against N gymnasium envs
stepped one by one in a Python loop, in one run.

    python benchmarks/env_step.py [--config experiments/example1.toml] [--sizes 1 8 64 512]
                                  [--seconds 2]

Both sides simulate the same product (the config's car and annotated LDBA, R_p or the
config's reward) with uniform random actions in [-1, 1]², and both auto-reset ended
episodes. The batched side is one ``ProductEnv`` of N environments; the peer is N
``LtlcertCarEnv`` (the single-environment gymnasium wrapper, whose ``step`` runs the same
code at N = 1) stepped in a loop, which is what a user without the vector API would write.
The ratio is batched / loop at the same N. Each side runs for ``--seconds`` after a warm-up;
one numpy thread is enough (the arrays are small), so set ``OPENBLAS_NUM_THREADS=1``.
"""

from __future__ import annotations

import argparse
import itertools
import time

import numpy as np

from ltlcert.config import build_task, load_config
from ltlcert.envs.gym import LtlcertCarEnv
from ltlcert.envs.product_env import ProductEnv

WARMUP = 20


def _rate(step, n_envs: int, seconds: float) -> float:
    """Environment steps per second of ``step()`` (one call steps ``n_envs``)."""
    for _ in range(WARMUP):
        step()
    calls, t0 = 0, time.perf_counter()
    while (elapsed := time.perf_counter() - t0) < seconds:
        for _ in range(10):
            step()
        calls += 10
    return calls * n_envs / elapsed


def _actions(rng: np.random.Generator, n_envs: int):
    """64 batches of uniform random actions, (n_envs, 2) each, again and again."""
    return itertools.cycle(rng.uniform(-1, 1, (64, n_envs, 2)).astype(np.float32))


def batched_rate(task, n_envs: int, seconds: float, rng: np.random.Generator) -> float:
    env = ProductEnv(task, n_envs, max_steps=200, seed=0)
    env.reset(seed=0)
    actions = _actions(rng, n_envs)
    return _rate(lambda: env.step(next(actions)), n_envs, seconds)


def loop_rate(task, n_envs: int, seconds: float, rng: np.random.Generator) -> float:
    envs = [LtlcertCarEnv(task, max_steps=200) for _ in range(n_envs)]
    for i, e in enumerate(envs):
        e.reset(seed=i)
    actions = _actions(rng, n_envs)

    def step():
        for e, a in zip(envs, next(actions)):
            _, _, terminated, truncated, _ = e.step(a)
            if terminated or truncated:
                e.reset()
    return _rate(step, n_envs, seconds)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--config", default="experiments/example1.toml")
    p.add_argument("--sizes", type=int, nargs="+", default=[1, 8, 64, 512])
    p.add_argument("--seconds", type=float, default=2.0)
    args = p.parse_args(argv)
    task = build_task(load_config(args.config))
    rng = np.random.default_rng(0)
    print(f"{args.config}: environment steps/s, {args.seconds:g} s per measurement")
    print(f"{'N':>5}  {'ProductEnv (batched)':>21}  {'N gym envs (loop)':>18}  {'ratio':>7}")
    for n in args.sizes:
        fast = batched_rate(task, n, args.seconds, rng)
        slow = loop_rate(task, n, args.seconds, rng)
        print(f"{n:>5}  {fast:>21,.0f}  {slow:>18,.0f}  {fast / slow:>6.1f}×")


if __name__ == "__main__":
    main()
