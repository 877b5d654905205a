"""Throughput of ``ltlcert.verify``: boxes per second for the network bounds and successor
sets, against named peers, and the wall time of certifying one example-1 policy.

* network bounds on the default (64, 64) actor: IBP (Gowal et al. 2018) vs CROWN ∩ IBP
  (Zhang et al. 2018), vectorised over boxes vs a simple loop calling it box by box;
* successor boxes (RK4): natural interval extension vs mean-value form (with the network's
  Jacobian), vectorised vs a per-box loop;
* a reach tube (``ltlcert.verify.tubes``: letters, mean-value step, cutting, re-tiling) in
  pieces × steps per second, against the bare closed-loop step it is built on;
* the zonotope closed-loop step (``ltlcert.verify.zonotopes``: DeepZ through the actor,
  mean-value car step, order reduction) in zonotopes per second, against the box
  mean-value step on the same sets (the peer it replaces);
* ``ltlcert certify``'s engine on a run directory, if one is given (``--run``).

Usage: ``python benchmarks/certify.py [--boxes 4096] [--run RUN_DIR --engine zonotopes
--arithmetic float64 --budget 600]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from ltlcert.rl.networks import BatchedMLP
from ltlcert.verify.controllers import PolicyController
from ltlcert.verify.network_bounds import network_output_bounds, observation_box
from ltlcert.verify.successors import successor_box


def _rate(fn, n: int, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return n / best


def _boxes(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    c = rng.uniform([-5, -5, -np.pi], [5, 5, np.pi], (n, 3))
    half = np.array([0.125, 0.125, np.pi / 24])
    return c - half, c + half


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--boxes", type=int, default=4096)
    parser.add_argument("--loop-boxes", type=int, default=128)
    parser.add_argument("--run", default=None, help="a run directory to certify")
    parser.add_argument("--grid", default="40x40x24")
    parser.add_argument("--hold", type=int, default=20)
    parser.add_argument("--budget", type=float, default=600.0)
    parser.add_argument("--engine", choices=("zonotopes", "tubes", "abstraction"),
                        default="zonotopes")
    parser.add_argument("--arithmetic", choices=("float32", "float64"), default="float64")
    args = parser.parse_args()
    torch.set_num_threads(1)
    n, nl = args.boxes, args.loop_boxes
    g = torch.Generator().manual_seed(0)
    actor = BatchedMLP(1, 4 + 3 + 1, 2, (64, 64), "tanh")
    for w, b in zip(actor.weights, actor.biases):
        w.copy_(torch.randn(w.shape, generator=g) / w.shape[1] ** 0.5)
        b.copy_(torch.randn(b.shape, generator=g) * 0.1)
    ctrl = PolicyController(actor, 3, 1)
    lo, hi = _boxes(n)
    q, v = np.zeros(n, dtype=int), np.ones(n, dtype=int)
    fixed = np.tile([1.0, 0, 0, 1], (n, 1))
    olo, ohi = observation_box(lo, hi, fixed)
    rows = [("network bounds, IBP", lambda: network_output_bounds(ctrl.net, olo, ohi, "ibp"), n),
            ("network bounds, CROWN-IBP ∩ IBP",
             lambda: network_output_bounds(ctrl.net, olo, ohi, "crown-ibp"), n),
            ("network bounds, CROWN ∩ IBP",
             lambda: network_output_bounds(ctrl.net, olo, ohi, "crown"), n),
            ("network bounds, CROWN-IBP, per-box loop",
             lambda: [network_output_bounds(ctrl.net, olo[i:i + 1], ohi[i:i + 1], "crown-ibp")
                      for i in range(nl)], nl),
            ("network bounds + Jacobian (CROWN-IBP)",
             lambda: ctrl.bounds_with_jacobian(lo, hi, q, v), n)]
    alo, ahi = ctrl.action_bounds(lo, hi, q, v)
    from ltlcert.verify.abstraction import _step

    dyn = {"dt": 0.1, "integrator": "rk4", "bounds": (-5, 5, -5, 5)}
    rows += [("successor boxes, natural (RK4)", lambda: successor_box(lo, hi, alo, ahi), n),
             ("successor boxes, natural, per-box loop",
              lambda: [successor_box(lo[i:i + 1], hi[i:i + 1], alo[i:i + 1], ahi[i:i + 1])
                       for i in range(nl)], nl),
             ("closed-loop step, mean-value (bounds + Jacobian + successor)",
              lambda: _step(ctrl, lo, hi, q, v, **dyn), n)]
    print("| what | boxes/s |")
    print("|---|---|")
    rates = {}
    for name, fn, count in rows:
        rates[name] = _rate(fn, count)
        print(f"| {name} | {rates[name]:,.0f} |")
    ibp = rates["network bounds, IBP"]
    print(f"\nthroughput vs IBP: CROWN-IBP {rates['network bounds, CROWN-IBP ∩ IBP'] / ibp:.2f}×, "
          f"CROWN {rates['network bounds, CROWN ∩ IBP'] / ibp:.2f}× (tighter, slower)")
    net_loop = rates["network bounds, CROWN-IBP ∩ IBP"] / rates["network bounds, CROWN-IBP, per-box loop"]
    succ_loop = rates["successor boxes, natural (RK4)"] / rates["successor boxes, natural, per-box loop"]
    print(f"vectorised vs per-box loop: CROWN-IBP {net_loop:.0f}×, successors {succ_loop:.0f}×")
    tube = _tube_rate(ctrl, n)
    step = rates["closed-loop step, mean-value (bounds + Jacobian + successor)"]
    print(f"reach tube: {tube:,.0f} pieces × steps/s, {tube / step:.2f}× the bare "
          "closed-loop step")
    zono = _zonotope_rate(ctrl, lo, hi, fixed, dyn)
    print(f"zonotope closed-loop step (order 20): {zono:,.0f} zonotopes/s, {zono / step:.2f}× "
          "the box mean-value step")
    if args.run:
        from ltlcert.abstraction.grid import parse_grid
        from ltlcert.config import build_task, config_from_dict
        from ltlcert.rl.train import load_agent
        from ltlcert.verify.refine import certify_controller

        from ltlcert.envs import initial_states
        from ltlcert.verify.tubes import certify_tubes

        agent, meta = load_agent(args.run)
        cfg = config_from_dict(meta["experiment"])
        task = build_task(cfg)
        pc = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc)
        gr = parse_grid(args.grid)
        t = time.perf_counter()
        if args.engine == "tubes":
            seed = int(cfg.evaluation.seed)
            pri = np.concatenate([initial_states(task.workspace, cfg.evaluation.n_initial, seed),
                                  initial_states(task.workspace, 1000, seed + 1)])
            cert = certify_tubes(pc, task, grid=(gr.nx, gr.ny, gr.nt), horizon=600,
                                 budget=args.budget, priority=pri)
        elif args.engine == "zonotopes":
            seed = int(cfg.evaluation.seed)
            pri = np.concatenate([initial_states(task.workspace, cfg.evaluation.n_initial, seed),
                                  initial_states(task.workspace, 1000, seed + 1)])
            pc = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc,
                                  arithmetic=args.arithmetic)
            cert = certify_tubes(pc, task, grid=(gr.nx, gr.ny, gr.nt), horizon=600,
                                 budget=args.budget, priority=pri, sets="zonotopes",
                                 start_width=(1e-5,) * 3, max_boxes=32, rest=False)
        else:
            cert = certify_controller(pc, task, grid=(gr.nx, gr.ny, gr.nt), hold=args.hold,
                                      horizon=600, budget=args.budget)
        print(f"\ncertify {args.run} ({args.engine}, {args.grid}, budget {args.budget:.0f} s): "
              f"{time.perf_counter() - t:.0f} s wall, {cert.partition.n_leaves} leaves, "
              f"{100 * cert.coverage()['certified']:.1f}% of the free workspace certified")


def _tube_rate(ctrl, n: int, steps: int = 20) -> float:
    """Pieces × steps per second of reach tubes from n small boxes over ``steps`` steps
    (``F a`` on a workspace whose a is out of reach, so no tube ends early)."""
    from ltlcert.envs.task import make_task
    from ltlcert.envs.workspace import Workspace
    from ltlcert.verify.abstraction import AutomatonTables
    from ltlcert.verify.tubes import tube_outcomes

    task = make_task("F a", Workspace((-5, 5, -5, 5), {"a": (4.9, 5.0, 4.9, 5.0)}))
    rng = np.random.default_rng(1)
    c = rng.uniform([-4, -4, -np.pi], [4, 4, np.pi], (max(n // 8, 1), 3))
    seen = [0]

    def count(j, lo, *_):
        seen[0] += len(lo)

    t = time.perf_counter()
    tube_outcomes(ctrl, AutomatonTables.from_task(task), c - 0.01, c + 0.01, steps + 1,
                  dt=0.1, integrator="rk4", bounds=(-5, 5, -5, 5), max_width=np.full(3, 0.05),
                  max_boxes=1000, trace=count)
    return seen[0] / (time.perf_counter() - t)


def _zonotope_rate(ctrl, lo, hi, fixed, dyn) -> float:
    """Zonotopes per second of one closed-loop step (the boxes as zonotopes, order 20)."""
    from ltlcert.verify.zonotopes import box_zonotope, closed_loop_zonotope

    c, G = box_zonotope(lo, hi, 23)
    return _rate(lambda: closed_loop_zonotope(ctrl.net, fixed, c, G, order=20, **dyn), len(lo))


if __name__ == "__main__":
    main()
