"""Environment steps per second: ltlcert's DDPG against Stable-Baselines3's, in one run.

    python benchmarks/ddpg.py [--steps 1500] [--hidden 400,300 64,64] [--threads 1] [--seeds 1,2,4]
                              [--sizes 400,300 256,256 64,64] [--skip-sb3]

Equal settings: the example-1 task, the same gymnasium wrapper (``ltlcert.envs.gym.
LtlcertCarEnv``), the same actor/critic sizes, batch 64, one gradient update per environment
step, OU noise, torch threads fixed for both. For each size of ``--hidden`` (the DDPG paper's
400-300 and the default config's 64-64), three measurements:

1. SB3 DDPG on the wrapper;
2. our learner (``ltlcert.rl.ddpg.DDPG`` + ``ReplayBuffer``) driven through the *same* wrapper,
   one seed — the strict like-for-like ratio;
3. ``ltlcert.rl.train.train`` itself (batched ``ProductEnv``, S seeds in lockstep; env-steps/s
   counts every seed's steps) for each ``--seeds`` value and network size, with the projected
   wall time of a 1,000,000-step run (per seed: the loop runs S seeds at the same rate).

Every timed window starts after the warm-up (``learning_starts``), so every step includes an
update. The machine is shared: keep ``--steps`` small. Each rate is given twice: per second of
wall time, and per second of this process's CPU time (``time.process_time``). With one torch
thread the CPU-time rate is what an idle core would give, so it is the robust figure under
shared load (both programs are measured the same way).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from contextlib import contextmanager

import numpy as np
import torch

from ltlcert.config import load_config
from ltlcert.envs.gym import LtlcertCarEnv
from ltlcert.rl.buffer import ReplayBuffer
from ltlcert.rl.ddpg import DDPG, DDPGConfig, ExplorationNoise
from ltlcert.rl.train import train

WARM = 200


class Timer:
    """Wall and CPU seconds of a window; ``rates(n)`` = (n / wall, n / cpu)."""

    def start(self) -> None:
        self.w0, self.c0 = time.perf_counter(), time.process_time()

    def stop(self) -> None:
        self.wall, self.cpu = time.perf_counter() - self.w0, time.process_time() - self.c0

    def rates(self, n: int) -> tuple[float, float]:
        return n / self.wall, n / self.cpu


@contextmanager
def timed(timer: Timer):
    timer.start()
    yield timer
    timer.stop()


def bench_sb3(env, hidden, steps: int) -> tuple[float, float]:
    from stable_baselines3 import DDPG as SB3DDPG
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise

    noise = OrnsteinUhlenbeckActionNoise(np.zeros(2), 0.2 * np.ones(2), theta=0.15, dt=1.0)
    model = SB3DDPG("MlpPolicy", env, learning_rate=1e-3, buffer_size=steps + WARM,
                    learning_starts=WARM, batch_size=64, tau=1e-3, gamma=0.99, train_freq=1,
                    gradient_steps=1, action_noise=noise, device="cpu", seed=0,
                    policy_kwargs={"net_arch": list(hidden)})
    model.learn(WARM + 64)
    with timed(Timer()) as t:
        model.learn(steps, reset_num_timesteps=False)
    return t.rates(steps)


def bench_ours_on_gym(env, hidden, steps: int) -> tuple[float, float]:
    """Our learner and buffer, stepping the same single gymnasium env as SB3."""
    cfg = DDPGConfig(hidden=tuple(hidden))
    od = env.observation_space.shape[0]
    agent = DDPG(od, 2, cfg)
    buf = ReplayBuffer(1, steps + 2 * WARM, od, 2)
    gen = torch.Generator().manual_seed(0)
    noise = ExplorationNoise(cfg, (1, 2), np.random.default_rng(0))
    obs, _ = env.reset(seed=0)
    timer = Timer()
    for t in range(WARM + steps):
        if t == WARM:
            timer.start()
        a = agent.act(torch.from_numpy(obs).view(1, 1, -1))[0].numpy() + noise()
        a = np.clip(a, -1, 1)
        obs2, r, term, trunc, _ = env.step(a[0])
        buf.add(obs[None], a, np.array([r]), obs2[None], np.array([term]), np.array([trunc]))
        obs = obs2
        if term or trunc:
            obs, _ = env.reset()
            noise.reset(np.ones(1, bool))
        if len(buf) >= 64:
            agent.update(buf.sample(64, gen), metrics=False)
    timer.stop()
    return timer.rates(steps)


def bench_train(cfg_path: str, hidden, seeds: int, steps: int, threads: int
                ) -> tuple[float, float]:
    """env steps/s (all seeds) of ``train`` after its warm-up."""
    timer = Timer()
    cfg = load_config(cfg_path, {"ddpg.hidden": list(hidden), "ddpg.learning_starts": WARM,
                                 "ddpg.threads": threads, "ddpg.checkpoint_every": 0})

    def clock(t):
        if t == WARM:
            timer.start()
        elif t == WARM + steps:
            timer.stop()

    with tempfile.TemporaryDirectory() as d:
        train(cfg, "uniform", WARM + steps, 0, d, n_seeds=seeds, callback=clock)
    return timer.rates(seeds * steps)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--hidden", nargs="*", default=["400,300", "64,64"],
                    help="sizes compared with SB3")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--seeds", default="1,2,4")
    ap.add_argument("--sizes", nargs="*", default=["400,300", "256,256", "64,64"],
                    help="network sizes for the train() table")
    ap.add_argument("--config", default="experiments/example1.toml")
    ap.add_argument("--skip-sb3", action="store_true")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    print(f"torch {torch.__version__}, threads {args.threads}, {args.steps} timed steps each")
    sb3 = {}
    for size in args.hidden:
        h = _size(size)
        env = LtlcertCarEnv(max_steps=200)
        ours = bench_ours_on_gym(env, h, args.steps)
        print(f"ours on the gym wrapper {h}: {ours[0]:7.1f} steps/s wall, "
              f"{ours[1]:7.1f} per CPU-s")
        if args.skip_sb3:
            continue
        sb3[h] = bench_sb3(env, h, args.steps)
        print(f"SB3 DDPG on the gym wrapper {h}: {sb3[h][0]:7.1f} steps/s wall, "
              f"{sb3[h][1]:7.1f} per CPU-s")
        print(f"ratio ours/SB3 {h} (same wrapper, 1 seed): {ours[0] / sb3[h][0]:.2f}x wall, "
              f"{ours[1] / sb3[h][1]:.2f}x CPU", flush=True)
    for size in args.sizes:
        h = _size(size)
        for s in (int(x) for x in args.seeds.split(",")):
            wall, cpu = bench_train(args.config, h, s, args.steps, args.threads)
            line = (f"train() {size:>8} seeds={s}: {wall:7.1f} env-steps/s wall, {cpu:7.1f} "
                    f"per CPU-s; 1M steps/seed: {1e6 * s / wall / 60:5.1f} min wall, "
                    f"{1e6 * s / cpu / 60:5.1f} min CPU")
            if h in sb3:
                line += f"; vs SB3 {wall / sb3[h][0]:.2f}x wall, {cpu / sb3[h][1]:.2f}x CPU"
            print(line, flush=True)


def _size(text: str) -> tuple[int, ...]:
    return tuple(int(x) for x in text.split(","))


if __name__ == "__main__":
    main()
