"""``ltlcert certify RUN_OR_POLICY``: prove where a trained policy satisfies φ on the car.

Example: ``ltlcert certify runs/example1-uniform-s0 --budget 600``

Three engines (``ltlcert.verify``): *zonotopes* (default for co-safety formulas) follows
the reachable set of a small box around each evaluation start for the whole horizon as one
zonotope per automaton branch; *tubes* does the same with a union of boxes; *abstraction*
builds the multi-step box abstraction of the closed loop and certifies
the boxes from which every abstract path reaches acceptance (or, for recurrence, the Büchi
fixed point); *regions* certifies tiles of the whole workspace × heading per automaton state
(``ltlcert.verify.regions``) and lists them in ``certify.json`` for ``ltlcert
check-certificate``. Every start of the evaluation sets (the config's n_initial states with
its evaluation seed, and 1,000 with seed + 1, as ``ltlcert reproduce``) is simulated, and the
command fails with exit status 2 if a certified start does not succeed (a soundness bug).

``--budget`` is the command's wall time, counted from its start (loading the policy and
translating the formula included): the evaluation starts are simulated first, against the
deadline's account (they are not cut: a budget below them and the writing is exceeded by
that much, and the search gets nothing), the local gain gets at most a tenth of what is
left, the search what remains less a reserve for ``certify.json`` and the figures, scaled
by a figure timed at the start (regions.png is not drawn when it no longer fits). The
region engine looks at the clock between tile-simulation steps and between chunks of every
propagation step, and keeps what it proved before the cut. Not cut: the simulation of the
evaluation starts, certify.json and certify.png, and a single step of any engine (the
abstraction engine computes its macro steps, its first round's included, in chunks against
the deadline, and gives up what is left as failing), so the command can run past the
budget by that much (the tests allow 3 s; docs/certification-regions.md).

Progress goes to stderr: a bar over the budget's seconds (with the share certified so far)
where stderr is a terminal, else a line per refinement round or pass (``--verbose`` shows
those lines beside the bar too).
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path

from ltlcert.console import get_logger

__all__ = ["register", "run", "ENGINES"]

log = get_logger(__name__)

ENGINES = ("auto", "zonotopes", "tubes", "abstraction", "regions")


def register(subparsers) -> None:
    p = subparsers.add_parser("certify", help="certify where a trained policy satisfies φ",
                              description="Sound abstraction of the closed loop (network "
                                          "bounds, interval successors, fixed points), "
                                          "refined within a budget; every certified "
                                          "evaluation start is simulated (JSON + heat maps).")
    p.add_argument("run", metavar="RUN_OR_POLICY",
                   help="a run directory of ltlcert train (or what load_agent accepts)")
    p.add_argument("--engine", choices=ENGINES, default="auto",
                   help="zonotopes: forward reach tubes of the evaluation starts' boxes, one "
                        "zonotope per automaton branch; tubes: the same as a union of boxes "
                        "(both co-safety only); abstraction: the multi-step box abstraction "
                        "and its fixed points (any formula); auto (default): zonotopes where "
                        "the LDBA has an accepting sink, else abstraction")
    p.add_argument("--arithmetic", choices=("float32", "float64"), default="float32",
                   help="the precision the policy is evaluated in: float32 (default; as the "
                        "env and ltlcert evaluate run it) or float64 (the same weights in "
                        "float64: a different deployment, certified and simulated as such)")
    p.add_argument("--start-width", type=float, default=None, metavar="W",
                   help="tubes/zonotopes: owners holding an evaluation start are halved to "
                        "this width (x, y and θ) before they are followed (default 0.04 for "
                        "tubes, 1e-5 for zonotopes)")
    p.add_argument("--order", type=int, default=20,
                   help="zonotopes: generators kept after each step, plus 3 (default 20)")
    p.add_argument("--max-width", type=float, default=0.05, metavar="W",
                   help="tubes: widest piece of a tube (default 0.05)")
    p.add_argument("--max-boxes", type=int, default=None, metavar="N",
                   help="tubes: pieces one tube may hold before it is given up; zonotopes: "
                        "automaton branches (default 1000 for tubes, 32 for zonotopes)")
    p.add_argument("--grid", default=None, metavar="NXxNYxNT",
                   help="base grid of (x, y, θ) boxes (default 40x40x24; regions: 20x20x24)")
    p.add_argument("--hold", type=int, default=20,
                   help="abstraction: car steps per abstract transition, the policy "
                        "re-bounded at each (default 20)")
    p.add_argument("--budget", type=float, default=600.0,
                   help="seconds for the whole command, the simulations of the evaluation "
                        "starts and of the certified sets and the writing included "
                        "(default 600)")
    p.add_argument("--split-width", type=float, nargs=3, default=(0.25, 0.25, 0.2),
                   metavar=("WX", "WY", "WT"),
                   help="regions: split a propagated set wider than this (default 0.25 "
                        "0.25 0.2)")
    p.add_argument("--max-pieces", type=int, default=128,
                   help="regions: pieces one tile's set may split into (default 128)")
    p.add_argument("--tile-samples", type=int, default=4, metavar="N",
                   help="regions: states simulated per tile and automaton state to order "
                        "and refute the tiles, the centre among them (default 4; the "
                        "simulation of every tile comes first and takes the budget's "
                        "largest share on steep policies)")
    p.add_argument("--samples", type=int, default=100_000,
                   help="regions: states simulated inside the certified sets, within the "
                        "budget (default 100000)")
    p.add_argument("--horizon", type=int, default=None,
                   help="steps within which φ must be accepted (default: the config's "
                        "evaluation horizon)")
    p.add_argument("--member", type=int, default=0, help="which seed of a batched run")
    p.add_argument("--method", choices=("crown-ibp", "crown", "ibp"), default="crown-ibp",
                   help="network bounds: crown-ibp (default; CROWN on the output layer over "
                        "IBP hidden bounds), crown (every layer), ibp")
    p.add_argument("--n-tight", type=int, default=1000,
                   help="size of the second evaluation set (seed + 1; default 1000)")
    p.add_argument("--out-dir", default=None,
                   help="where certify.json / certify.png go (default: a training run's "
                        "directory; for a policy directory runs/certify/NAME, never the "
                        "policy's own)")
    p.add_argument("--json", action="store_true", help="print the JSON result")
    p.set_defaults(func=run)


def run(args) -> int:
    import time

    t0 = time.perf_counter()          # the budget counts from here (issue 27 item 5)
    from ltlcert.abstraction.grid import parse_grid
    from ltlcert.config import build_task, config_from_dict
    from ltlcert.outputs import output_dir
    from ltlcert.rl.train import load_agent
    from ltlcert.verify.certificate import evaluation_sets
    from ltlcert.verify.controllers import PolicyController
    from ltlcert.verify.threads import single_thread

    _check_numbers(args)      # before the simulations, not after them
    single_thread()       # torch and BLAS (ltlcert.verify.threads)
    from ltlcert.verify.certificate import figure_seconds

    unit = figure_seconds()   # imports matplotlib (3 s on a busy core) and times a figure
    src = Path(args.run)
    run_dir = src if src.is_dir() else src.parent
    # A training run's directory takes its certificate; a policy directory (a committed
    # archive's) is never written into: its certificate goes to runs/certify/<name>.
    dest = output_dir(args.out_dir if args.out_dir is not None else
                      run_dir if (run_dir / "checkpoint.pt").is_file() else
                      Path("runs") / "certify" / run_dir.name, "--out-dir")
    engine_name = args.engine
    g = parse_grid(args.grid if args.grid is not None else
                   ("20x20x24" if engine_name == "regions" else "40x40x24"))
    budget = float(args.budget)
    if not budget >= 0:
        from ltlcert.errors import ConfigError

        raise ConfigError(f"--budget must be ≥ 0 seconds, got {args.budget}")
    agent, meta = load_agent(src)
    cfg = config_from_dict(meta["experiment"])
    task = build_task(cfg)
    horizon = cfg.evaluation.horizon if args.horizon is None else int(args.horizon)
    ctrl = PolicyController(agent.actor, task.ldba.n_states, task.ldba.n_acc,
                            member=args.member, method=args.method,
                            arithmetic=args.arithmetic)
    sets = evaluation_sets(cfg, task, args.n_tight)
    with _budget_bar(budget) as clock:
        res, cert, regions, first = _certify(args, src, dest, cfg, task, ctrl, sets, g,
                                             horizon, t0, budget, clock, unit)
    if args.json:
        print(json.dumps(res))
    else:
        _print(res, cert, regions, budget, first)
    return 0


def _budget_bar(budget: float):
    """A bar over the budget's seconds (tqdm's ETA: the time left of it, the most the
    command takes)."""
    from ltlcert.console import bar

    if not math.isfinite(budget):
        return bar(None, desc="certify", unit="s")
    return bar(budget, desc="certify", unit="s",
               bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s of the "
                          "budget [{elapsed}<{remaining}{postfix}]")


def _certify(args, src, dest, cfg, task, ctrl, sets, g, horizon, t0, budget, clock, unit):
    import time

    import numpy as np

    from ltlcert.verify.certificate import finish_certificate
    from ltlcert.verify.controllers import simulate
    from ltlcert.verify.refine import certify_controller
    from ltlcert.verify.steepness import local_gain

    def tick(postfix: str | None = None) -> None:
        elapsed = time.perf_counter() - t0
        clock.update(max(min(elapsed, clock.total or elapsed) - clock.n, 0.0))
        if postfix is not None:
            clock.set_postfix_str(postfix)

    log.info("simulating %s from their initial states for %d steps",
             " and ".join(f"{len(v)} states ({k})" for k, v in sets.items()), horizon)
    # the final simulations first: the search gets what is left of the budget. They are
    # not cut (every certified start is simulated): a budget below them is exceeded by
    # them, and the search then gets nothing (the summary's phases say so)
    end = t0 + budget - _reserve(args.engine, unit)
    success = {k: simulate(ctrl, task, v, horizon) for k, v in sets.items()}
    first = next(iter(sets))
    now = time.perf_counter()
    # the local gain is a diagnostic: at most a tenth of what is left, over the steps done
    gain = {"set": first, **local_gain(ctrl, task, sets[first], horizon,
                                       deadline=now + 0.1 * max(end - now, 0.0))}
    left = end - time.perf_counter()
    tick("search")
    # a line per round where no bar shows the same numbers
    level = logging.DEBUG if not clock.disable else logging.INFO

    def progress(entry):
        if "pass" in entry:      # the region engine's batches
            tick(f"pass {entry['pass']}, {entry['certified_pairs']} (tile, state) pairs")
            log.log(level, "pass %s: %s of %s proved, %s (tile, state) pairs certified, "
                    "%.0f s", entry["pass"], entry["proved"], entry["tried"],
                    entry["certified_pairs"], entry["seconds"])
        else:
            tick(f"round {entry['round']}, {100 * entry['certified']:.1f}% certified")
            log.log(level, "round %s: %s leaves%s, certified %.1f%% of the free workspace "
                    "(q0), %.0f s", entry["round"], entry["leaves"],
                    f" ({entry['tried']} followed)" if "tried" in entry else "",
                    100 * entry["certified"], entry["seconds"])

    engine = _engine(args.engine, task)
    log.info("searching with the %s engine for up to %.0f s", engine, max(left, 0.0))
    t_search = time.perf_counter()
    regions = None
    if engine == "regions":
        regions, cert = _regions(args, ctrl, task, cfg, src, (g.nx, g.ny, g.nt), horizon,
                                 end, budget, progress)
    elif engine in ("tubes", "zonotopes"):
        from ltlcert.verify.tubes import certify_tubes

        zono = engine == "zonotopes"
        start = args.start_width if args.start_width is not None else (1e-5 if zono else 0.04)
        boxes = args.max_boxes if args.max_boxes is not None else (32 if zono else 1000)
        w = _positive(start, "--start-width"), _positive(args.max_width, "--max-width")
        cert = certify_tubes(ctrl, task, grid=(g.nx, g.ny, g.nt), horizon=horizon,
                             budget=max(left, 0.0), max_width=(w[1],) * 3,
                             start_width=(w[0],) * 3,
                             max_boxes=_positive(boxes, "--max-boxes"),
                             sets="zonotopes" if zono else "boxes",
                             order=_positive(args.order, "--order"),
                             # zonotopes: phase 2's base cells (0.25 wide) of a steep policy
                             # never certify; the budget goes to the evaluation starts
                             rest=not zono,
                             priority=np.concatenate(list(sets.values())), progress=progress)
    else:
        cert = certify_controller(ctrl, task, grid=(g.nx, g.ny, g.nt), hold=args.hold,
                                  horizon=horizon, budget=max(left, 0.0), progress=progress)
    t_finish = time.perf_counter()

    def time_for(units: float) -> bool:       # a figure is drawn only where it fits
        return t0 + budget - time.perf_counter() >= units * unit

    res = finish_certificate(cert, ctrl, task, sets, horizon, dest, {
        "run": str(src), "member": args.member, "method": args.method, "engine": engine,
        "arithmetic": args.arithmetic,
        "bounds": {"crown": "CROWN ∩ IBP", "crown-ibp": "CROWN-IBP ∩ IBP",
                   "ibp": "IBP"}[args.method],
        "experiment": cfg.name if hasattr(cfg, "name") else None,
        **({"regions": regions} if regions is not None else {})},
        success=success, gain=gain)
    if regions is not None:
        from ltlcert.verify.regions import plot_regions

        res["regions_figure"] = (str(plot_regions(cert, task, dest / "regions.png"))
                                 if time_for(_FIGURE_UNITS["regions"]) else None)
    res["wall_seconds"] = time.perf_counter() - t0
    res["phases"] = {"before_search": t_search - t0, "search": t_finish - t_search,
                     "after_search": time.perf_counter() - t_finish}
    tick("done")
    return res, cert, regions, first


def _print(res, cert, regions, budget: float, first: str) -> None:
    """The text report of a certificate (stdout)."""
    print(f"certified: {100 * res['coverage']['certified']:.1f}% of the free workspace "
          f"(q0, V full) in {cert.settings['seconds']:.0f} s "
          f"(command: {res['wall_seconds']:.0f} s of a {budget:g} s budget: "
          + ", ".join(f"{k.replace('_', ' ')} {v:.1f} s" for k, v in res["phases"].items())
          + ")")
    for row in (regions or {}).get("volumes", []):
        sat = row.get("certified_of_satisfiable")
        print(f"q{row['q']}: {100 * row['certified_of_free']:.2f}% of the free volume"
              + (f", {100 * sat:.2f}% of the satisfiable volume" if sat is not None
                 else ""))
    if regions is not None:
        ch = regions["check"]
        print(f"{ch['samples']} states sampled in {len(regions['sets'])} certified sets: "
              f"{ch['violations']} violations")
    for name, row in res["starts"].items():
        frac = row["certified_of_success"]
        print(f"{name}: {row['success']}/{row['n']} succeed in simulation, "
              f"{row['certified']} certified"
              + (f" ({100 * frac:.1f}% of the successes)" if frac is not None else ""))
    g = res["local_gain"]
    print(f"local gain of the actions along the {first} trajectories (a lower bound, "
          f"δ = {g['delta']}): median {g['median']:.2f}, 90th percentile {g['p90']:.2f}, "
          f"max {g['max']:.1f}")
    print("json:", res["json"])
    print("figure:", res["figure"])


def _check_numbers(args) -> None:
    """Refuse a non-positive size or width at once (an engine would only after the
    simulations of the evaluation starts)."""
    for flag, value in (("--order", args.order), ("--max-width", args.max_width),
                        ("--start-width", args.start_width), ("--max-boxes", args.max_boxes),
                        ("--max-pieces", args.max_pieces)):
        if value is not None:
            _positive(value, flag)
    for w in args.split_width:
        _positive(w, "--split-width")


#: What the figures cost, in units of ``figure_seconds()`` (a one-panel figure timed at the
#: start): certify.png measured 6.9 s and regions.png 4.4 s (9,600 leaves) where the unit
#: took 0.45 s, so 15 and 10 units; 1.25 times that is kept.
_FIGURE_UNITS = {"certify": 19.0, "regions": 12.5}


def _reserve(engine: str, unit: float) -> float:
    """Seconds of the budget kept after the search: 1 s for summarising and writing
    certify.json, and the figures at this process's measured speed."""
    return 1.0 + unit * (_FIGURE_UNITS["certify"]
                         + (_FIGURE_UNITS["regions"] if engine == "regions" else 0.0))


def _regions(args, ctrl, task, cfg, src, grid, horizon, end, budget, progress):
    """The region engine, its volumes against the abstraction's satisfiable cells, and the
    simulation of ``--samples`` states in the certified sets (a certified one that fails
    raises SoundnessError), all before ``end`` (``time.perf_counter()``)."""
    import time

    from ltlcert.errors import SoundnessError
    from ltlcert.verify.check import policy_digest, read_sets, sample_sets
    from ltlcert.verify.regions import (certified_sets, certify_regions, region_volumes,
                                        satisfiable_cells)

    # the abstraction's satisfiable set (the volumes' denominator; ~16 s on a busy core for
    # example 1): at most a quarter of what is left, else the volumes go without it
    cells, sat = satisfiable_cells(cfg, task, deadline=time.perf_counter()
                                   + 0.25 * max(end - time.perf_counter(), 0.0))
    # a tenth of what is left (at least 5 s where the budget allows) for the sampled check
    search_end = end - max(min(5.0, 0.5 * (end - time.perf_counter())),
                           0.1 * (end - time.perf_counter()))
    cert = certify_regions(ctrl, task, grid=grid, horizon=horizon, budget=budget,
                           deadline=search_end, order=_positive(args.order, "--order"),
                           split_width=tuple(_positive(w, "--split-width")
                                             for w in args.split_width),
                           max_pieces=_positive(args.max_pieces, "--max-pieces"),
                           samples=_positive(args.tile_samples, "--tile-samples"),
                           progress=progress)
    records = certified_sets(cert)
    sets = read_sets(records, cert.tables, task.workspace.bounds.as_tuple(), horizon)
    check = sample_sets(ctrl, task, sets, horizon, max(int(args.samples), 0), seed=1,
                        deadline=end)
    if check["violations"]:
        v = check["first_violations"][0]
        raise SoundnessError(f"{check['violations']} sampled state(s) of certified sets fail "
                             f"in simulation, e.g. {v['state']} in set {v['set']}: the "
                             "certificate is unsound (a bug in ltlcert.verify); please report it")
    policy = src / "policy.npz" if src.is_dir() else src
    return {"sets": records, "volumes": region_volumes(cert, cells, sat),
            "satisfiable": {"grid": [int(n) for n in cells.shape],
                            "what": "Pmax > 0 of the grid abstraction "
                                    "(ltlcert.certify.paper.config_instance)",
                            "computed": sat is not None},
            "check": check,
            "policy_sha256": policy_digest(policy) if policy.is_file() else None}, cert


def _engine(name: str, task) -> str:
    """``auto``: zonotopes where the LDBA has an accepting sink (co-safety), else
    abstraction."""
    if name != "auto":
        return name
    from ltlcert.verify.abstraction import AutomatonTables

    return "abstraction" if AutomatonTables.from_task(task).buchi else "zonotopes"


def _positive(x, flag: str):
    from ltlcert.errors import ConfigError

    if not x > 0:
        raise ConfigError(f"{flag} must be positive, got {x}")
    return x
