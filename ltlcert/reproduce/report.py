"""From job results to ``summary.json``, Markdown tables and figures.

Numbers per (config, method), over the seeds that finished:

* ``success_*`` — success rate on the 30 fixed initial states (the paper's measure): mean and
  sample std over seeds, per seed, and a 95% Clopper–Pearson interval per seed and pooled
  over seeds (all seeds' trials as one binomial sample — it ignores the seed-to-seed spread,
  which the std shows);
* ``success_1000_*`` — the same on the large set (1,000 states by default; an independent
  draw, evaluation seed + 1) for tight intervals;
* ``*_over_satisfiable*`` — success among the states where the abstraction says Pmax(φ) > 0;
* ``satisfiable_fraction`` — the fraction of the 30 states with Pmax > 0 (and of the large set);
* ``gap_vs_fixed`` (method ``uniform``) — ours minus standard, pooled, with Newcombe's interval
  (conditional on the trained seeds); ``gap_vs_fixed_seeds`` — the same difference with Welch's
  t interval over the per-seed rates (the seed-level question; ``ci`` None below 2 seeds).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Container, Mapping, Sequence

import numpy as np

from ltlcert.reproduce.jobs import METHODS, PAPER_SUCCESS, QUICK_LABEL, Job
from ltlcert.reproduce.runner import is_done, load_result
from ltlcert.reproduce.stats import (binomial_greater_than, clopper_pearson,
                                     mann_whitney_greater, mean_std, newcombe_difference,
                                     t_greater_than, welch_difference)
from ltlcert.outputs import atomic_write_text, finite_json, with_schema

__all__ = ["summarize", "finished_ids", "finished_evaluations", "markdown_tables",
           "write_report", "format_table", "console_table", "run_label", "seed_level_table"]

METHOD_NAMES = {"fixed": "standard (fixed q₀)", "uniform": "ours (uniform q_init)"}


def _rate_block(prefix: str, succ: Sequence[np.ndarray]) -> dict[str, Any]:
    """Mean/std over seeds, per-seed rates and CIs, pooled CI of per-seed 0/1 arrays."""
    rates = [float(s.mean()) if s.size else float("nan") for s in succ]
    k = [int(s.sum()) for s in succ]
    n = [int(s.size) for s in succ]
    m, sd = mean_std(rates)
    return {f"{prefix}_mean": m, f"{prefix}_std": sd, f"{prefix}_per_seed": rates,
            f"{prefix}_ci_per_seed": [list(clopper_pearson(a, b)) for a, b in zip(k, n)],
            f"{prefix}_ci_pooled": list(clopper_pearson(sum(k), sum(n))),
            f"{prefix}_successes": sum(k), f"{prefix}_trials": sum(n)}


def run_label(quick: bool, steps: int, seeds: int, configs: int) -> str | None:
    """The warning printed on every output of a run that is not the paper's budget."""
    if quick:
        return QUICK_LABEL
    if steps < 1_000_000 or seeds < 3 or configs < len(PAPER_SUCCESS):
        return (f"REDUCED RUN — {steps:,} steps, {seeds} seed(s) where a (config, method) "
                f"has fewest, {configs} config(s); "
                f"not the paper's budget (1,000,000 steps × ≥ 3 seeds × 4 configs)")
    return None


def finished_ids(jobs: Sequence[Job], work: Path) -> set[str]:
    """The ids of the jobs of the graph that finished with their current parameters."""
    return {j.id for j in jobs if is_done(Path(work), j)}


def finished_evaluations(jobs: Sequence[Job], done: Container[str]
                         ) -> dict[tuple[str, str], list[Job]]:
    """The finished ``evaluate`` jobs (ids in ``done``) of every (config stem, method) of the
    graph, by seed (empty lists for the pairs with none)."""
    out: dict[tuple[str, str], list[Job]] = {
        (j.id.split("/")[1], m): [] for j in jobs if j.kind == "evaluate" for m in METHODS}
    for j in jobs:
        if j.kind == "evaluate" and j.id in done:
            out[j.id.split("/")[1], j.id.split("/")[2]].append(j)
    for evals in out.values():
        evals.sort(key=lambda j: j.params["seed"])
    return out


def summarize(jobs: Sequence[Job], work: Path, meta: Mapping[str, Any],
              done: Container[str] | None = None) -> dict[str, Any]:
    """``summary.json``: {config stem: {method: numbers}} (see the module docstring);
    ``done``: the finished job ids, if the caller has read the markers already."""
    work = Path(work)
    ids = finished_ids(jobs, work) if done is None else done
    done = {j.id: j for j in jobs if j.id in ids}
    evaluations = finished_evaluations(jobs, done)
    stems = list(dict.fromkeys(j.id.split("/")[1] for j in jobs))
    out: dict[str, Any] = {}
    for stem in stems:
        sat = load_result(work, f"satisfiable/{stem}") if f"satisfiable/{stem}" in done else None
        audit = load_result(work, f"audit/{stem}") if f"audit/{stem}" in done else None
        out[stem] = {}
        for method in METHODS:
            out[stem][method] = _method_entry(stem, method, evaluations.get((stem, method), []),
                                              work, sat, audit, done, meta)
        if out[stem]["uniform"]["seeds"] and out[stem]["fixed"]["seeds"]:
            u, f = out[stem]["uniform"], out[stem]["fixed"]
            for pre in ("success", "success_1000"):
                d, lo, hi = newcombe_difference(u[f"{pre}_successes"], u[f"{pre}_trials"],
                                                f[f"{pre}_successes"], f[f"{pre}_trials"])
                u[f"gap_vs_fixed{pre[7:]}"] = {"difference": d, "ci": [lo, hi],
                                               "method": "Newcombe hybrid score, pooled"}
            d, lo, hi = welch_difference(u["success_per_seed"], f["success_per_seed"])
            u["gap_vs_fixed_seeds"] = {
                "difference": d, "ci": None if lo is None else [lo, hi],
                "method": "Welch t over per-seed rates (30 states)"}
            u["gap_vs_fixed_mann_whitney"] = {
                "p_one_sided": mann_whitney_greater(u["success_per_seed"],
                                                    f["success_per_seed"]),
                "method": "Mann–Whitney U, one-sided (H1: ours > standard), per-seed rates "
                          "(30 states)"}
    return out


def _rho(x: float | None) -> str:
    return "–" if x is None else f"{x:.2f}"


def _crossval_rows(run: str, result: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per member (seed) of a crossval result on the 30 states: the abstraction's
    numbers (shared) with that member's DDPG success, agreement and critic ranking."""
    if result.get("status") != "ok":
        return [{"run": run, "status": result.get("status")}]
    shared = dict(result["result"]["sets"]["initial_states"])
    members = shared.pop("members")
    return [{"run": run, **shared, **m} for m in members]


def _method_entry(stem: str, method: str, evals: list[Job], work: Path, sat, audit,
                  done: Mapping[str, Job], meta: Mapping[str, Any]) -> dict[str, Any]:
    res = [load_result(work, j.id) for j in evals]
    e: dict[str, Any] = {"seeds": len(res), "seed_ids": [j.params["seed"] for j in evals],
                         "steps": int(evals[0].params["steps"]) if evals else 0}
    if res:
        e["episode_steps"] = res[0]["episode_steps"]
        e["horizon"] = int(evals[0].params["horizon"])
    for name, pre in (("eval", "success"), ("tight", "success_1000")):
        succ = [np.asarray(r[name]["success"], dtype=bool) for r in res]
        e.update(_rate_block(pre, succ))
        e[f"n_states{pre[7:]}"] = int(succ[0].size) if succ else 0
        if sat is not None:
            mask = np.asarray(sat[name]["satisfiable"], dtype=bool)
            key = "satisfiable_fraction" + pre[7:]
            e[key] = float(mask.mean())
            e.update(_rate_block(f"{pre}_over_satisfiable", [s[mask] for s in succ]))
    if sat is None:
        e["satisfiable_fraction"] = float("nan")
    else:
        e["abstraction_grid"] = sat["grid"]
    paper = PAPER_SUCCESS.get(stem, {}).get(method)
    e["paper_success"] = paper
    if paper is not None and res:
        e["vs_paper"] = e["success_mean"] - paper
        e["meets_paper"] = bool(e["success_mean"] >= paper - 1e-9)
    if paper is not None and len(res) >= 2:
        e["vs_paper_tests"] = {
            "t_one_sample_p": t_greater_than(e["success_per_seed"], paper),
            "binomial_pooled_p": binomial_greater_than(e["success_successes"],
                                                       e["success_trials"], paper),
            "method": "one-sided, H1: success > the paper's k/30: one-sample t over the "
                      "per-seed rates (seed level); exact binomial over the pooled traces"}
    e["audit"] = _audit_summary(audit)
    cv = [(j.params["run"], load_result(work, j.id)) for j in done.values()
          if j.kind == "crossval" and j.id.startswith(f"crossval/{stem}/{method}/")]
    if cv:
        e["crossval"] = [row for run, r in cv for row in _crossval_rows(run, r)]
    e.update({k: meta[k] for k in ("quick", "label") if k in meta})
    e["provenance"] = _provenance(stem, method, work, done)
    return e


def _provenance(stem: str, method: str, work: Path, done: Mapping[str, Job]) -> dict[str, Any]:
    """Where the training jobs of (stem, method) ran: commits, dirty trees, CPUs, versions,
    time — from each job's own record (older records without it: the run's config.json)."""
    rows = []
    for j in sorted((j for j in done.values() if j.kind == "train"
                     and j.id.startswith(f"train/{stem}/{method}/")), key=lambda j: j.id):
        r = load_result(work, j.id)
        if "git_commit" not in r:
            cfg_path = Path(work) / "runs" / j.params["run"] / "config.json"
            cfg = json.loads(cfg_path.read_text()) if cfg_path.exists() else {}
            r = {**{k: cfg.get(k) for k in ("git_commit", "git_dirty", "versions")}, **r}
        rows.append({"job": j.id, **{k: r.get(k) for k in
                     ("git_commit", "git_dirty", "cpu", "versions", "wall_s", "cpu_s")}})
        if j.params["config"]["ddpg"].get("flush_denormals"):   # absent when off: old keys
            rows[-1]["flush_denormals"] = True
    return {"jobs": rows,
            "commits": sorted({r["git_commit"] for r in rows if r["git_commit"]}),
            "git_dirty": any(bool(r["git_dirty"]) for r in rows)}


def _audit_summary(audit: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The audit's headline numbers (``ltlcert.certify.paper.audit_config``), or None."""
    if audit is None:
        return None
    if audit.get("status") != "ok":
        return {"status": audit.get("status"), "reason": audit.get("reason")}
    r = audit["result"]
    cells = r.get("mdp_states") or 0
    return {"status": "ok", "grid": r.get("meta", {}).get("grid"),
            "satisfiable_cells_fraction": r["satisfiable_initial"] / cells if cells else None,
            "gamma_star_empirical": r.get("gamma_star_empirical"),
            "gamma_star_empirical_initial": r.get("gamma_star_empirical_initial"),
            "gamma_star_bound": {str(b["r_g"]): b.get("gamma_star_bound")
                                 for b in r.get("bounds", [])},
            "fail_initial": {f"{row['r_g']}@{row['gamma']}": row["fail_initial"]
                             for row in r.get("sweep", [])}}


# -- Markdown ---------------------------------------------------------------------------------
def format_table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> str:
    """A GitHub Markdown table (cells as given)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return "\n".join(lines) + "\n"


def _pct(x: float | None) -> str:
    return "–" if x is None or not np.isfinite(x) else f"{100 * x:.1f}%"


def _ms(e: Mapping[str, Any], pre: str) -> str:
    if not e.get("seeds") or f"{pre}_mean" not in e:
        return "–"
    return f"{100 * e[pre + '_mean']:.1f} ± {100 * e[pre + '_std']:.1f}%"


def _ci(ci: Sequence[float] | None) -> str:
    return "–" if not ci else f"[{100 * ci[0]:.1f}, {100 * ci[1]:.1f}]"


def _per_seed(e: Mapping[str, Any], pre: str) -> str:
    if not e.get("seeds"):
        return "–"
    return "; ".join(f"s{s}: {100 * r:.1f}% {_ci(c)}" for s, r, c in
                     zip(e["seed_ids"], e[f"{pre}_per_seed"], e[f"{pre}_ci_per_seed"]))


def _per_rg(d: Mapping[str, Any] | None) -> str:
    """``{"50.0": 0.97423}`` → ``r_g 50: 0.9742`` (one entry per r_g; – for none)."""
    if not d:
        return "–"
    return "; ".join(f"r_g {float(k):g}: " + ("–" if v is None else f"{v:.4g}")
                     for k, v in d.items())


def markdown_tables(summary: Mapping[str, Any], label: str | None = None) -> str:
    """Tables 1–3 (Markdown) of a summary."""
    head = f"**{label}**\n\n" if label else ""
    t1, t2, t3 = [], [], []
    for stem, by in summary.items():
        f, u = by["fixed"], by["uniform"]
        gap = u.get("gap_vs_fixed")
        gap_s = "–" if not gap else f"{100 * gap['difference']:+.1f} pp {_ci(gap['ci'])}"
        seed_gap = u.get("gap_vs_fixed_seeds")
        seed_s = "–" if not seed_gap or seed_gap["ci"] is None else _ci(seed_gap["ci"])
        t1.append([stem, _pct(f["paper_success"]), _ms(f, "success"),
                   _ci(f.get("success_ci_pooled")), _pct(u["paper_success"]),
                   _ms(u, "success"), _ci(u.get("success_ci_pooled")), gap_s, seed_s,
                   f"{u['seeds']}/{f['seeds']}", f"{u['steps']:,}"])
        for m, e in (("fixed", f), ("uniform", u)):
            g = u.get("gap_vs_fixed_1000") if m == "uniform" else None
            t2.append([stem, METHOD_NAMES[m], e.get("n_states_1000", 0),
                       _ms(e, "success_1000"), _ci(e.get("success_1000_ci_pooled")),
                       "–" if not g else f"{100 * g['difference']:+.1f} pp {_ci(g['ci'])}",
                       _per_seed(e, "success")])
            t3.append([stem, METHOD_NAMES[m], _pct(e.get("satisfiable_fraction")),
                       _pct(e.get("satisfiable_fraction_1000")),
                       _ms(e, "success_over_satisfiable"),
                       _ci(e.get("success_over_satisfiable_ci_pooled")),
                       _ms(e, "success_1000_over_satisfiable"),
                       _ci(e.get("success_1000_over_satisfiable_ci_pooled"))])
    audits = [[stem, "×".join(map(str, a.get("grid") or [])),
                _pct(a.get("satisfiable_cells_fraction")),
                _per_rg(a.get("gamma_star_empirical_initial")), _per_rg(a.get("gamma_star_bound"))]
               for stem, by in summary.items()
               if (a := by["uniform"].get("audit")) and a.get("status") == "ok"]
    extra = ("" if not audits else
             "\n### Audit (exact, on the abstraction; ltlcert.certify) — empirical γ* per r_g "
             "from the initial cells, and the proof's bound\n\n"
             + format_table(["config", "grid", "satisfiable cells", "γ* empirical",
                             "γ* bound"], audits))
    cv = [[stem, METHOD_NAMES[m], f"s{r['seed']}", _pct(r["ddpg_success"]),
           _pct(r["abstraction_pmax_mean"]), _pct(r["abstraction_p_star_mean"]),
           _pct(r["abstraction_controller_success"]), _pct(r["agreement_ddpg_vs_controller"]),
           _rho(r["critic_vs_exact_spearman"])]
          for stem, by in summary.items() for m, e in by.items()
          for r in e.get("crossval", []) if "ddpg_success" in r]
    if cv:
        extra += ("\n### Cross-validation on the 30 states (ltlcert.certify.crossval; "
                  "abstraction on the satisfiability grid)\n\n"
                  + format_table(["config", "method", "seed", "DDPG success",
                                  "abstraction Pmax", "abstraction P_π*", "π* as controller",
                                  "agreement DDPG/controller", "critic~v* (Spearman)"], cv))
    return (head
            + "### Table 1 — success rate on the 30 fixed initial states (paper's measure)\n\n"
            + "mean ± std over seeds; 95% Clopper–Pearson interval of all seeds' trials pooled;"
              " gap = ours − standard (pooled, Newcombe 95% interval). Pooled intervals treat"
              " every (seed, state) trace as independent: they hold for these trained seeds."
              " The seed-level interval (Welch t over the per-seed rates) is the one for a new"
              " seed.\n\n"
            + format_table(["config", "paper standard", "standard", "95% CI", "paper ours",
                            "ours", "95% CI", "gap (ours − std)", "gap, seed level (Welch)",
                            "seeds", "steps"], t1)
            + seed_level_table(summary)
            + "\n### Table 2 — success on the large evaluation set, and per seed\n\n"
            + "per seed: rate on the 30 states with its own 95% Clopper–Pearson interval.\n\n"
            + format_table(["config", "method", "states", "success", "95% CI (pooled)",
                            "gap (ours − std)", "per seed (30 states)"], t2)
            + "\n### Table 3 — satisfiable states (abstraction: Pmax(φ) > 0) and success "
              "among them\n\n"
            + format_table(["config", "method", "satisfiable (30)", "satisfiable (large)",
                            "success / satisfiable (30)", "95% CI", "success / satisfiable "
                            "(large)", "95% CI"], t3) + extra)


def console_table(summary: Mapping[str, Any], label: str | None = None) -> str:
    """A compact plain-text table for the terminal."""
    lines = [label] if label else []
    lines.append(f"{'config':<16}{'method':<9}{'success':>16}{'95% CI':>15}"
                 f"{'large set':>11}{'/satisf.':>10}{'paper':>8}")
    for stem, by in summary.items():
        for m, e in by.items():
            lines.append(f"{stem:<16}{m:<9}{_ms(e, 'success'):>16}"
                         f"{_ci(e.get('success_ci_pooled')):>15}"
                         f"{_pct(e.get('success_1000_mean')):>11}"
                         f"{_pct(e.get('success_over_satisfiable_mean')):>10}"
                         f"{_pct(e.get('paper_success')):>8}")
    return "\n".join(lines)


def _provenance_lines(summary: Mapping[str, Any]) -> str:
    """The commits the training jobs ran at (from their records, not from this invocation,
    so that a report regenerated from the archive is the same file)."""
    jobs: dict[str, list[str]] = {}
    dirty = False
    for by in summary.values():
        for e in by.values():
            prov = e.get("provenance", {})
            dirty |= bool(prov.get("git_dirty"))
            for r in prov.get("jobs", []):
                jobs.setdefault(r["git_commit"] or "unknown", []).append(r["job"])
    if not jobs:
        return "No training job has finished.\n"
    lines = ["Training jobs ran at these commits (per-job records: `summary.json`, "
             "`provenance`):\n"]
    lines += [f"* `{c[:12]}`: {len(ids)} job(s)" for c, ids in sorted(jobs.items())]
    if dirty:
        lines.append("* some ran on a tree with uncommitted changes (git_dirty)")
    mixed = _mixed_arithmetic(summary)
    if mixed:
        lines.append("\nTrained with flushed denormals (`ddpg.flush_denormals`; it changes "
                     "values below 1.2e-38 only) beside IEEE-trained seeds of the same "
                     "(config, method): " + ", ".join(f"`{j}`" for j in mixed))
    return "\n".join(lines) + "\n"


def _mixed_arithmetic(summary: Mapping[str, Any]) -> list[str]:
    """The flushed training jobs of every (config, method) whose jobs mix flushed and IEEE
    arithmetic (a plan's ``flushed_groups``); empty where each uses one kind throughout."""
    out = []
    for by in summary.values():
        for e in by.values():
            rows = e.get("provenance", {}).get("jobs", [])
            flushed = [r["job"] for r in rows if r.get("flush_denormals")]
            if flushed and len(flushed) < len(rows):
                out += flushed
    return out


def _p(x: float | None) -> str:
    return "–" if x is None else (f"{x:.3f}" if x >= 0.001 else f"{x:.1e}")


def _seed_rates(e: Mapping[str, Any]) -> str:
    return ", ".join(f"{100 * r:.1f}" for r in e.get("success_per_seed", [])) or "–"


def seed_level_table(summary: Mapping[str, Any]) -> str:
    """Table 1b: per-seed rates and the seed-level tests of each config."""
    rows = []
    for stem, by in summary.items():
        f, u = by["fixed"], by["uniform"]
        g = u.get("gap_vs_fixed_seeds")
        mw = u.get("gap_vs_fixed_mann_whitney") or {}
        tu, tf = u.get("vs_paper_tests") or {}, f.get("vs_paper_tests") or {}
        rows.append([stem, f"{f['seeds']}/{u['seeds']}", _seed_rates(f), _seed_rates(u),
                     "–" if not g or g["ci"] is None else _ci(g["ci"]),
                     _p(mw.get("p_one_sided")), _p(tu.get("t_one_sample_p")),
                     _p(tf.get("t_one_sample_p"))])
    return ("\n### Table 1b — seed-level tests (30 states)\n\n"
            "Per-seed success rates (%); gap ours − standard: Welch 95% interval and the "
            "one-sided Mann–Whitney U p-value (H1: ours > standard); p-values of one-sided "
            "one-sample t tests H1: mean over seeds > the paper's k/30, for each method.\n\n"
            + format_table(["config", "seeds (std/ours)", "standard per seed",
                            "ours per seed", "gap, Welch 95%", "Mann–Whitney p",
                            "ours > paper: t p", "standard > paper: t p"], rows))


# -- files ------------------------------------------------------------------------------------
def write_report(jobs: Sequence[Job], work: Path, out: Path, meta: Mapping[str, Any],
                 figures: bool = True, written: list[Path] | None = None,
                 done: Container[str] | None = None) -> dict[str, Any]:
    """Write ``summary.json``, ``tables.md``, ``run.json`` and the figures into ``out``
    (unless no run has been evaluated yet and ``out`` already holds a report); the paths
    written are appended to ``written``, so that the caller reports what it did. ``done``:
    the finished job ids (read from the markers once, here, if not given)."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    done = finished_ids(jobs, work) if done is None else done
    summary = summarize(jobs, work, meta, done)
    if (out / "summary.json").exists() and not any(
            e["seeds"] for by in summary.values() for e in by.values()):
        return summary   # nothing evaluated yet: keep the report that is there
    # "schema" sits beside the config stems: it is no config name (a stem is a file name).
    atomic_write_text(out / "summary.json", json.dumps(
        with_schema("summary", finite_json(summary)), indent=1, sort_keys=True,
        allow_nan=False) + "\n")
    atomic_write_text(out / "tables.md", "# Reproduction of the paper's Tables\n\n"
                      + _provenance_lines(summary) + "\n"
                      + markdown_tables(summary, meta.get("label")))
    atomic_write_text(out / "run.json", json.dumps(with_schema("reproduce_run", meta),
                                                   indent=1, sort_keys=True) + "\n")
    paths = [out / "summary.json", out / "tables.md", out / "run.json"]
    if figures:
        from ltlcert.reproduce.figures import write_figures

        paths += write_figures(jobs, work, out, summary, done, meta.get("label"))
    if written is not None:
        written += paths
    return summary
