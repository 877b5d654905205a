"""summary.json shape and numbers, Markdown tables, intervals — on hand-made job results."""

import json
import math

import numpy as np
import pytest
from scipy.stats import binomtest, ttest_ind

from ltlcert.reproduce.jobs import Plan, build_jobs
from ltlcert.reproduce.report import (_provenance_lines, format_table, markdown_tables,
                                      summarize)
from ltlcert.reproduce.runner import _atomic_json, job_dir
from ltlcert.reproduce.stats import clopper_pearson, mean_std, newcombe_difference

# Seed → successes on the 30 states (first k succeed) and on the 1000-state set.
RESULTS = {("fixed", 0): (15, 400), ("fixed", 1): (21, 500),
           ("uniform", 0): (27, 900), ("uniform", 1): (24, 850)}
UNSAT = [29]   # the abstraction says state 29 of the 30 cannot satisfy φ


CROSSVAL = {"n": 30, "abstraction_pmax_mean": 1.0, "abstraction_p_star_mean": 0.9,
            "abstraction_controller_success": 0.8, "members": [
                {"seed": 0, "ddpg_success": 0.5, "agreement_ddpg_vs_controller": 0.6,
                 "agreement_ddpg_vs_pstar": 0.5, "critic_vs_exact_spearman": 0.25},
                {"seed": 1, "ddpg_success": 0.7, "agreement_ddpg_vs_controller": 0.9,
                 "agreement_ddpg_vs_pstar": 0.8, "critic_vs_exact_spearman": None}]}


def _fake(work, crossval=False, flushed=()):
    jobs = build_jobs(Plan(configs=("example1",), seeds=2, steps=1000, audit=False,
                           crossval=crossval, flushed_groups=flushed))
    for j in jobs:
        if j.kind == "evaluate":
            k30, k1000 = RESULTS[j.params["method"], j.params["seed"]]
            res = {"episode_steps": 200, "trained_steps": 1000,
                   "eval": {"success": [1] * k30 + [0] * (30 - k30)},
                   "tight": {"success": [1] * k1000 + [0] * (1000 - k1000)}}
        elif j.kind == "satisfiable":
            sat = np.ones(30, int)
            sat[UNSAT] = 0
            res = {"grid": [4, 4, 4], "eval": {"satisfiable": sat.tolist()},
                   "tight": {"satisfiable": [1] * 1000}}
        elif j.kind == "crossval":
            res = {"status": "ok", "result": {"sets": {"initial_states": CROSSVAL}}}
        elif j.kind == "train":
            res = {"git_commit": f"c0mm1t-{j.params['method']}", "git_dirty": False,
                   "cpu": "test CPU", "wall_s": 1.5, "cpu_s": 1.4}
        else:
            res = {}
        _atomic_json(job_dir(work, j.id) / "result.json", res)
        _atomic_json(job_dir(work, j.id) / "done.json", {"key": j.key})
    return jobs


def test_summary_schema_and_numbers(tmp_path):
    meta = {"quick": False, "label": None, "command": "ltlcert reproduce", "git_commit": "x",
            "versions": {"python": "3"}}
    s = summarize(_fake(tmp_path), tmp_path, meta)
    json.dumps(s, allow_nan=False)   # plain, finite JSON
    assert set(s) == {"example1"} and set(s["example1"]) == {"fixed", "uniform"}
    for m in ("fixed", "uniform"):
        e = s["example1"][m]
        for key, typ in (("success_mean", float), ("success_std", float), ("seeds", int),
                         ("steps", int), ("satisfiable_fraction", float)):
            assert isinstance(e[key], typ), key
        assert e["seeds"] == 2 and e["steps"] == 1000 and e["episode_steps"] == 200
        assert e["satisfiable_fraction"] == pytest.approx(29 / 30)
        assert e["paper_success"] == {"fixed": 23 / 30, "uniform": 25 / 30}[m]
        assert e["quick"] is False and "command" not in e   # invocation-independent
        prov = e["provenance"]
        assert [r["job"] for r in prov["jobs"]] == [f"train/example1/{m}/s0",
                                                    f"train/example1/{m}/s1"]
        assert prov["commits"] == [f"c0mm1t-{m}"] and prov["git_dirty"] is False
        assert prov["jobs"][0]["cpu"] == "test CPU" and prov["jobs"][0]["wall_s"] == 1.5
    f, u = s["example1"]["fixed"], s["example1"]["uniform"]
    assert f["success_per_seed"] == [0.5, 0.7]
    assert f["success_mean"] == pytest.approx(0.6)
    assert f["success_std"] == pytest.approx(np.std([0.5, 0.7], ddof=1))
    ci = binomtest(36, 60).proportion_ci(0.95, "exact")   # independent CP
    assert f["success_ci_pooled"] == pytest.approx([ci.low, ci.high])
    assert f["success_1000_mean"] == pytest.approx(0.45)
    # Success among the satisfiable states: state 29 never succeeded in these results.
    assert u["success_over_satisfiable_per_seed"] == pytest.approx([27 / 29, 24 / 29])
    assert u["success_over_satisfiable_trials"] == 58
    assert u["gap_vs_fixed"]["difference"] == pytest.approx(51 / 60 - 36 / 60)
    lo, hi = u["gap_vs_fixed"]["ci"]
    assert lo < u["gap_vs_fixed"]["difference"] < hi
    # Seed level: Welch's t interval of the per-seed rates (independent: scipy's ttest_ind).
    seeds = u["gap_vs_fixed_seeds"]
    welch = ttest_ind(u["success_per_seed"], f["success_per_seed"], equal_var=False)
    ci = welch.confidence_interval(0.95)
    assert seeds["difference"] == pytest.approx(51 / 60 - 36 / 60)
    assert seeds["ci"] == pytest.approx([max(ci.low, -1), min(ci.high, 1)])
    assert seeds["ci"][1] - seeds["ci"][0] > hi - lo     # 2 seeds: far wider than pooled
    assert u["meets_paper"] is True and f["meets_paper"] is False
    # Seed-level tests against scipy: Mann–Whitney (ours > standard), t vs the paper's k/30.
    from scipy.stats import mannwhitneyu, ttest_1samp

    assert u["gap_vs_fixed_mann_whitney"]["p_one_sided"] == pytest.approx(mannwhitneyu(
        [0.9, 0.8], [0.5, 0.7], alternative="greater").pvalue)
    for e, rates, k in ((u, [0.9, 0.8], 51), (f, [0.5, 0.7], 36)):
        t = e["vs_paper_tests"]
        assert t["t_one_sample_p"] == pytest.approx(ttest_1samp(
            rates, e["paper_success"], alternative="greater").pvalue)
        assert t["binomial_pooled_p"] == pytest.approx(binomtest(
            k, 60, e["paper_success"], alternative="greater").pvalue)


def test_missing_seeds_are_reported_not_invented(tmp_path):
    jobs = _fake(tmp_path)
    (job_dir(tmp_path, "evaluate/example1/uniform/s1") / "done.json").unlink()
    e = summarize(jobs, tmp_path, {})["example1"]["uniform"]
    assert e["seeds"] == 1 and e["success_per_seed"] == [0.9] and e["success_std"] == 0.0


def test_markdown_tables_format():
    assert format_table(["a", "b"], [[1, "x"], ["y", 2.5]]) == (
        "| a | b |\n|---|---|\n| 1 | x |\n| y | 2.5 |\n")


def test_markdown_tables_of_a_summary(tmp_path):
    s = summarize(_fake(tmp_path), tmp_path, {})
    md = markdown_tables(s, "REDUCED RUN — test")
    assert md.startswith("**REDUCED RUN — test**")
    d, lo, hi = newcombe_difference(51, 60, 36, 60)
    wlo, whi = s["example1"]["uniform"]["gap_vs_fixed_seeds"]["ci"]
    assert (f"| example1 | 76.7% | 60.0 ± 14.1% | [46.5, 72.4] | 83.3% | 85.0 ± 7.1% | "
            f"[73.4, 92.9] | +25.0 pp [{100 * lo:.1f}, {100 * hi:.1f}] | "
            f"[{100 * wlo:.1f}, {100 * whi:.1f}] | 2/2 | 1,000 |") in md
    assert "| example1 | standard (fixed q₀) | 96.7% | 100.0% |" in md
    assert "s0: 50.0% [31.3, 68.7]; s1: 70.0% [50.6, 85.3]" in md
    assert md.count("### Table") == 4
    p_mw = s["example1"]["uniform"]["gap_vs_fixed_mann_whitney"]["p_one_sided"]
    assert f"| example1 | 2/2 | 50.0, 70.0 | 90.0, 80.0 | [{100 * wlo:.1f}, {100 * whi:.1f}] | " \
           f"{p_mw:.3f} |" in md


def test_crossval_rows(tmp_path):
    jobs = _fake(tmp_path, crossval=True)
    assert any(j.kind == "crossval" for j in jobs)    # ltlcert.certify.crossval is present
    s = summarize(jobs, tmp_path, {})
    rows = s["example1"]["uniform"]["crossval"]
    # two runs (seeds 0 and 1, unbatched) × two members in each fake result: a row per member
    assert len(rows) == 4 and [r["ddpg_success"] for r in rows[:2]] == [0.5, 0.7]
    md = markdown_tables(s)
    assert ("| example1 | ours (uniform q_init) | s0 | 50.0% | 100.0% | 90.0% | 80.0% | "
            "60.0% | 0.25 |") in md
    assert ("| example1 | ours (uniform q_init) | s1 | 70.0% | 100.0% | 90.0% | 80.0% | "
            "90.0% | – |") in md


def test_intervals_against_known_values():
    # Newcombe (1998), Table II example (56/70 vs 48/80), method 10: 0.0524 to 0.3339.
    d, lo, hi = newcombe_difference(56, 70, 48, 80)
    assert (d, round(lo, 4), round(hi, 4)) == (pytest.approx(0.2), 0.0524, 0.3339)
    assert clopper_pearson(0, 30) == (0.0, pytest.approx(0.1157, abs=1e-4))
    assert clopper_pearson(0, 0) == (0.0, 1.0)
    assert mean_std([0.5]) == (0.5, 0.0)
    assert all(math.isnan(x) for x in mean_std([]))


def test_audit_numbers_per_r_g():
    from ltlcert.reproduce.report import _per_rg

    assert _per_rg({"50.0": 0.974235, "500.0": None}) == "r_g 50: 0.9742; r_g 500: –"
    assert _per_rg(None) == "–"


def test_label_counts_finished_seeds_not_planned_ones(tmp_path):
    """A full-budget plan whose seeds have not all finished is labelled REDUCED."""
    from ltlcert.reproduce.jobs import Plan, build_jobs
    from ltlcert.reproduce.pipeline import _finished_label
    from ltlcert.reproduce.runner import _atomic_json, is_done, job_dir

    def label():
        return _finished_label(plan, jobs, {j.id for j in jobs if is_done(tmp_path, j)})

    def mark_done(work, job):
        _atomic_json(job_dir(work, job.id) / "result.json", {})
        _atomic_json(job_dir(work, job.id) / "done.json", {"key": job.key})

    plan = Plan(seeds=3)
    jobs = build_jobs(plan)
    assert label().startswith("REDUCED RUN — 1,000,000 steps, 0 seed(s) where")
    for j in jobs:
        if j.kind == "evaluate" and not j.id.endswith("/s2"):
            mark_done(tmp_path, j)
    assert "2 seed(s) where a (config, method) has fewest, 4 config(s)" in label()
    for j in jobs:
        if j.kind == "evaluate":
            mark_done(tmp_path, j)
    assert label() is None


def test_seeds_trained_with_flushed_denormals_are_listed_where_they_mix(tmp_path):
    meta = {"quick": False, "label": None, "command": "c", "git_commit": "x", "versions": {}}
    plain = summarize(_fake(tmp_path / "a"), tmp_path / "a", meta)
    assert "flushed denormals" not in _provenance_lines(plain)
    assert all("flush_denormals" not in r for by in plain.values() for e in by.values()
               for r in e["provenance"]["jobs"])      # old records keep their shape
    s = summarize(_fake(tmp_path / "b", flushed=("example1/uniform/s1",)), tmp_path / "b",
                  meta)
    rows = s["example1"]["uniform"]["provenance"]["jobs"]
    assert [r.get("flush_denormals", False) for r in rows] == [False, True]
    text = _provenance_lines(s)
    assert "Trained with flushed denormals" in text and "`train/example1/uniform/s1`" in text
    assert "`train/example1/uniform/s0`" not in text.split("flushed denormals")[1]
    # Every seed of a (config, method) flushed: one arithmetic throughout, nothing listed.
    both = ("example1/uniform/s0", "example1/uniform/s1")
    s = summarize(_fake(tmp_path / "c", flushed=both), tmp_path / "c", meta)
    assert "Trained with flushed denormals" not in _provenance_lines(s)
