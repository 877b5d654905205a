"""``ltlcert train``: train DDPG policies on an experiment (the paper's Algorithm 2).

    ltlcert train CONFIG [--method fixed|uniform] [--steps N] [--seed S] [--seeds K]
                  [--out DIR] [--set KEY=VALUE ...] [--no-resume] [--no-progress] [--json]

``--seeds K`` trains K independent seeds S, S+1, …, S+K−1 at once in one process (batched
networks; each seed keeps its own environment, replay buffer and one update per step). An
existing checkpoint in DIR is resumed (same configuration required; the checkpoint interval
and the thread count may change). DIR is locked while training: a second train, or an
evaluate that writes, on it is refused. ``--set`` overrides a config key, e.g.
``--set ddpg.hidden=[64,64]``. The progress bar (steps, ETA, recent return and success) is
drawn on stderr where it is a terminal (``ltlcert --progress on|off`` decides otherwise);
``--json`` prints what was trained as one JSON object (``ltlcert.train_result/1``).
"""

from __future__ import annotations

import argparse

__all__ = ["register"]


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train DDPG policies on an experiment config",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("config", help="experiment TOML, e.g. experiments/example1.toml")
    p.add_argument("--method", choices=("fixed", "uniform"), default=None,
                   help="q_init at episode start: q_0 (standard) or uniform (the paper's); "
                        "default: the config's episode.q_init")
    p.add_argument("--steps", type=int, default=None, help="env steps per seed "
                   "(default: training.steps)")
    p.add_argument("--seed", type=int, default=None, help="first seed (default: training.seed)")
    p.add_argument("--seeds", type=int, default=1, help="number of seeds trained at once")
    p.add_argument("--out", default=None, help="run directory (default runs/NAME-METHOD-sSEED)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value (repeatable)")
    p.add_argument("--no-resume", action="store_true", help="ignore an existing checkpoint")
    p.add_argument("--progress-every", type=int, default=25_000, metavar="STEPS",
                   help="steps between two evaluations written to progress.csv (default "
                        "25000; 0: none)")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar (as ltlcert --progress off)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=_run)


def _run(args) -> int:
    import json
    import time

    from ltlcert.config import load_config, parse_override
    from ltlcert.console import bars_enabled
    from ltlcert.outputs import with_schema
    from ltlcert.rl.train import train

    cfg = load_config(args.config, dict(parse_override(s) for s in args.set))
    t0 = time.perf_counter()
    res = train(cfg, args.method, args.steps, args.seed, args.out, resume=not args.no_resume,
                n_seeds=args.seeds, progress=bars_enabled() and not args.no_progress,
                progress_every=args.progress_every)
    if args.json:
        seed = cfg.training.seed if args.seed is None else args.seed
        print(json.dumps(with_schema("train_result", {
            "run_dir": str(res.run_dir), "experiment": cfg.name,
            "method": args.method or cfg.episode.q_init, "seed": seed, "n_seeds": args.seeds,
            "seed_ids": list(range(seed, seed + args.seeds)), "steps": res.steps,
            "episodes": len(res.curves), "wall_s": time.perf_counter() - t0})))
        return 0
    print(f"trained {res.steps} steps × {args.seeds} seed(s); run directory: {res.run_dir}")
    return 0
