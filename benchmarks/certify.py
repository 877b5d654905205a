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
* ``ltlcert certify``'s engine on a run directory, if one is given (``--run``);
* ``--anchor``: a case with a reference answer (issue 27 item 6). The hand-made heading
  network (``heading_network``, every ReLU stable) on ``F a``, a = [2, 4.5] × [−4.5, 4.5],
  over the states x ∈ [−1, 2], |θ| ≤ π/2: its true region there is found by simulating a
  dense uniform sample, and each engine (boxes, zonotopes, regions), given the same budget,
  is scored by the share of the sample's successful states that its certificate covers
  (certified/true), next to its wall time. A covered state that fails would be a soundness
  bug; the count is printed (it must be 0).

Usage: ``python benchmarks/certify.py [--boxes 4096] [--run RUN_DIR --engine zonotopes
--arithmetic float64 --budget 600] [--anchor --anchor-budget 60 --anchor-samples 20000]``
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


#: The anchor's states: x ∈ [−1, 2], all y, |θ| ≤ π/2 (east of them lies a).
ANCHOR_BOX = ([-1.0, -5.0, -np.pi / 2], [2.0, 5.0, np.pi / 2])


def anchor(budget: float = 60.0, samples: int = 20000, grid=(10, 10, 16), horizon: int = 200,
           seed: int = 2) -> list[dict]:
    """Certified/true ratio and wall time of each engine on the anchor (module docstring).
    Returns one row per engine: engine, seconds, certified (sampled states covered), true
    (sampled states that succeed), ratio, violations (covered states that fail)."""
    from ltlcert.envs.task import make_task
    from ltlcert.envs.workspace import Workspace
    from ltlcert.verify.controllers import heading_network
    from ltlcert.verify.regions import certify_regions, time_to_accept
    from ltlcert.verify.tubes import certify_tubes

    task = make_task("F a", Workspace((-5, 5, -5, 5), {"a": (2.0, 4.5, -4.5, 4.5)}))
    n_q, m = task.ldba.n_states, task.ldba.n_acc
    ctrl = PolicyController(heading_network(n_q, m, {0: 0.0}), n_q, m, arithmetic="float64")
    rng = np.random.default_rng(seed)
    pts = rng.uniform(ANCHOR_BOX[0], ANCHOR_BOX[1], (samples, 3))
    true = np.isfinite(time_to_accept(ctrl, task, pts, np.zeros(samples, dtype=np.int64),
                                      horizon))
    starts = rng.uniform(ANCHOR_BOX[0], ANCHOR_BOX[1], (200, 3))   # as evaluation starts
    runs = {
        "boxes": lambda: certify_tubes(ctrl, task, grid=grid, horizon=horizon, budget=budget,
                                       priority=starts),
        "zonotopes": lambda: certify_tubes(ctrl, task, grid=grid, horizon=horizon,
                                           budget=budget, priority=starts, sets="zonotopes",
                                           start_width=(1e-5,) * 3, max_boxes=32,
                                           rest=False),
        "regions": lambda: certify_regions(ctrl, task, grid=grid, horizon=horizon,
                                           budget=budget, split_width=(0.5, 0.5, 0.2),
                                           max_pieces=256, passes=1, within=ANCHOR_BOX)}
    rows = []
    for name, fn in runs.items():
        t = time.perf_counter()
        cert = fn()
        sec = time.perf_counter() - t
        cov = cert.covers(pts)
        rows.append({"engine": name, "seconds": sec, "certified": int((cov & true).sum()),
                     "true": int(true.sum()), "ratio": float((cov & true).sum() / true.sum()),
                     "violations": int((cov & ~true).sum())})
    return rows


def print_anchor(rows: list[dict], budget: float, samples: int) -> None:
    print(f"\nanchor: heading network on F a, x ∈ [−1, 2], |θ| ≤ π/2; true region from "
          f"{samples:,} sampled states; budget {budget:g} s per engine")
    print("| engine | certified/true | certified states | violations | seconds |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['engine']} | {r['ratio']:.3f} | {r['certified']:,} of {r['true']:,} | "
              f"{r['violations']} | {r['seconds']:.1f} |")


def main(argv=None) -> None:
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
    parser.add_argument("--anchor", action="store_true",
                        help="only the anchor: engines scored against a known true region")
    parser.add_argument("--anchor-budget", type=float, default=60.0)
    parser.add_argument("--anchor-samples", type=int, default=20000)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    if args.anchor:
        print_anchor(anchor(args.anchor_budget, args.anchor_samples), args.anchor_budget,
                     args.anchor_samples)
        return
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
