"""``ltlcert audit CONFIG``: check the paper's theorem exactly on the grid abstraction.

Examples
--------
``ltlcert audit experiments/example1.toml --gammas 0.5,0.9,0.99 --rg 5,50,500``
``ltlcert audit --example lure --json``   (a hand-made counterexample, proofs/findings.md)
"""

from __future__ import annotations

import json

from ltlcert.errors import ConfigError

__all__ = ["register"]


def _floats(text: str, key: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ConfigError(f"{key} must be comma-separated numbers, got {text!r}") from None
    if not values:       # an empty sweep would fail deep inside the audit (IndexError)
        raise ConfigError(f"{key} must list at least one number, got {text!r}")
    return values


def register(subparsers) -> None:
    p = subparsers.add_parser("audit", help="exact (γ, r_g) audit of the theorem",
                              description="Solve the shaped-reward optimum on the finite "
                                          "product exactly for each (γ, r_g), compare its "
                                          "satisfaction probability with Pmax, and report the "
                                          "proof's constants (proofs/theorem.md).")
    p.add_argument("config", nargs="?", metavar="CONFIG", help="experiment TOML file")
    p.add_argument("--example", choices=("lure", "detour", "gamble"),
                   help="audit a hand-made instance instead of a config")
    p.add_argument("--gammas", default=None,
                   help="comma-separated discount factors per abstract step "
                        "(0.5,0.8,0.9,0.95,0.98,0.99,0.995)")
    p.add_argument("--ddpg-gamma", type=float, default=None, metavar="G",
                   help="instead of --gammas: audit DDPG's objective with discount G per Δt "
                        "step — γ = G**hold per abstract step and r_n scaled by the Δt steps "
                        "it spans (a config only)")
    p.add_argument("--rg", default=None, help="comma-separated r_g values "
                                              "(default: config r_g ×0.1, ×1, ×10)")
    p.add_argument("--grid", default="24x24x12", metavar="NXxNYxNT", help="cells (24x24x12)")
    p.add_argument("--hold", type=int, default=4, help="Δt steps per abstract step (4)")
    p.add_argument("--samples", type=int, default=8, help="sample points per cell (8)")
    p.add_argument("--trap-semantics", choices=("terminate", "absorb"), default="terminate",
                   help="terminate: entering a trap pays r_d once and ends the run (Algorithm "
                        "2, the training env); absorb: trap states keep paying r_d")
    p.add_argument("--reward-kind", choices=("paper", "potential"), default=None,
                   help="reward to audit: R_p (paper) or the potential reward of issue 14 "
                        "(default: the config's reward.kind; paper for --example)")
    p.add_argument("--guidance", action="store_true",
                   help="add the config's guidance shaping (the exact values of its "
                        "[guidance] abstraction, scale guidance.shaping or 1) to the audited "
                        "reward: potential shaping, so no row may change (a config only)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a config value (dotted key, e.g. --set reward.r_d=-100)")
    p.add_argument("--out-dir", default=None, help="write audit_<name>.json/.png here")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run)


def run(args) -> int:
    gammas = _floats("0.5,0.8,0.9,0.95,0.98,0.99,0.995" if args.gammas is None else args.gammas,
                     "--gammas")
    r_gs = None if args.rg is None else _floats(args.rg, "--rg")
    _check_inputs(args)
    res = (_audit_example if args.example else _audit_config)(args, gammas, r_gs)
    res.pop("_maps", None)
    if args.json:
        from ltlcert.outputs import with_schema

        print(json.dumps(with_schema("audit", res), default=str))
    else:
        _print(res)
    return 0


def _check_inputs(args) -> None:
    """Refuse what would be silently ignored or fail only after the sweep."""
    if args.example and args.config:
        raise ConfigError(f"give CONFIG or --example, not both (got {args.config!r} and "
                          f"--example {args.example})")
    if not args.example and not args.config:
        raise ConfigError("ltlcert audit needs CONFIG or --example")
    if args.example and args.guidance:
        raise ConfigError("--guidance shapes a config's reward; --example has no config")
    if args.example and args.set:
        raise ConfigError("--set overrides a config's values; --example has no config")
    if args.ddpg_gamma is not None and (args.gammas is not None or args.example):
        raise ConfigError("--ddpg-gamma sets the discount of a config's audit itself: give "
                          "it without --gammas and without --example")
    if args.out_dir:
        from ltlcert.outputs import output_dir

        output_dir(args.out_dir, "--out-dir")


def _audit_example(args, gammas: list[float], r_gs: list[float] | None) -> dict:
    from ltlcert.certify.audit import audit_instance, write_json
    from ltlcert.certify.examples import EXAMPLES

    inst, _ = EXAMPLES[args.example]()
    kind = args.reward_kind or "paper"
    res = audit_instance(inst, gammas, [10.0, 100.0] if r_gs is None else r_gs,
                         reward_kind=kind)
    if args.out_dir:
        suffix = "" if kind == "paper" else f"_{kind}"
        write_json(res, f"{args.out_dir}/audit_{args.example}{suffix}.json")
    return res


def _audit_config(args, gammas: list[float], r_gs: list[float] | None) -> dict:
    from ltlcert.abstraction.grid import parse_grid
    from ltlcert.certify.paper import audit_config
    from ltlcert.config import load_config, parse_override

    cfg = load_config(args.config, dict(parse_override(t) for t in args.set))
    grid = parse_grid(args.grid, tuple(cfg.workspace.bounds))
    return audit_config(cfg, gammas, r_gs, grid=grid, hold=args.hold, samples=args.samples,
                        trap_semantics=args.trap_semantics, out_dir=args.out_dir,
                        reward_kind=args.reward_kind, ddpg_gamma=args.ddpg_gamma,
                        guidance=args.guidance)


def _print(res: dict) -> None:
    from ltlcert.commands._text import cell, table

    a = res["automaton"]
    print(f"{res['name']}: {res['states']} product states, {res['satisfiable']} satisfiable")
    print(f"  hypotheses: H_A {cell(a['H_A'])}, H_P {cell(res['H_P'])}, Proposition P "
          f"{cell(a['proposition_P'])}; H_C fails at {res['H_C_fails_at']} states")
    if "time_scale" in res:
        t = res["time_scale"]
        print(f"  DDPG's objective: γ = {t['ddpg_gamma']} per Δt step = {t['gamma']:.6g} per "
              f"abstract step of {t['hold']} Δt steps; r_n = {t['r_n_per_step']} per Δt "
              f"step = {t['r_n_per_abstract_step']:.6g} per abstract step")
    print("  constants: " + ", ".join(f"{k} = {cell(v)}" for k, v in res["constants"].items()))
    if res["reward_kind"] != "paper":
        print(f"  reward: {res['reward_kind']}; Theorem C constants: "
              + ", ".join(f"{k} = {cell(v)}" for k, v in (res.get("theorem_C") or {}).items()))
    print("\n  Bounds of the proof and the empirical γ* (the least γ of the sweep from which "
          "π* never fails)")
    print(table(["r_g", "proof: γ* ≤", "proof: r_g >", "empirical γ*"],
                [[cell(b["r_g"]), b["gamma_star_bound"], b.get("rg_star_bound"),
                  res["gamma_star_empirical"][str(b["r_g"])]] for b in res["bounds"]]))
    print("\n  Sweep: states where π* fails to satisfy φ although Pmax > 0")
    print(table(["r_g", "γ", "π* fails", "of them initial", "max Pmax − P_π*",
                 "not maximal"],
                [[cell(r["r_g"]), r["gamma"], r["fail_all"], r["fail_initial"],
                  r.get("max_gap"), r.get("not_max_all", "–")] for r in res["sweep"]]))
