"""Resumable scheduling: done-markers, skipped jobs, failures, and a killed reproduction."""

import json

import numpy as np
import pytest

from ltlcert.config import load_config
from ltlcert.reproduce.jobs import Job, Plan, build_jobs
from ltlcert.reproduce.pipeline import reproduce
from ltlcert.reproduce.runner import _atomic_json, is_done, job_dir, load_result, run_jobs
from ltlcert.reproduce.tasks import satisfiable_mask

TINY = dict(configs=("example1",), seeds=1, steps=300, n_eval=4, n_tight=6, horizon=30,
            grid=(6, 6, 4), ddpg={"hidden": [8, 8], "learning_starts": 100,
                                  "batch_size": 16}, audit=False, crossval=False)


def _graph():
    return [Job("a", "noop", {"x": 1}), Job("b", "noop", {"x": 2}, ("a",)),
            Job("bad", "no-such-kind", {}), Job("c", "noop", {"x": 3}, ("bad",)),
            Job("d", "noop", {"x": 4}, ("c",))]


def test_finished_jobs_are_skipped_and_failures_block_dependants(tmp_path):
    rep = run_jobs(_graph(), tmp_path)
    assert sorted(rep.ran) == ["a", "b"] and set(rep.failed) == {"bad"}
    assert sorted(rep.blocked) == ["c", "d"] and not rep.complete
    assert "KeyError" in (job_dir(tmp_path, "bad") / "error.txt").read_text()
    assert load_result(tmp_path, "b") == {"echo": {"x": 2}, "pid": load_result(tmp_path,
                                                                              "b")["pid"]}
    again = run_jobs(_graph(), tmp_path)
    assert sorted(again.skipped) == ["a", "b"] and again.ran == []
    changed = [Job("a", "noop", {"x": 10})]   # new params → new key → rerun
    assert not is_done(tmp_path, changed[0]) and run_jobs(changed, tmp_path).ran == ["a"]


def test_limit_stops_like_a_kill_and_the_rerun_finishes_the_rest(tmp_path):
    jobs = [Job(f"j{i}", "noop", {"i": i}, (f"j{i - 1}",) if i else ()) for i in range(5)]
    assert run_jobs(jobs, tmp_path, limit=2).ran == ["j0", "j1"]
    rep = run_jobs(jobs, tmp_path)
    assert rep.skipped == ["j0", "j1"] and rep.ran == ["j2", "j3", "j4"]


def test_killed_reproduction_resumes_to_the_same_summary(tmp_path):
    plan = Plan(**TINY)
    full, rep = reproduce(plan, tmp_path / "out_full", tmp_path / "w_full", n_jobs=1,
                          command="test", figures=False)
    assert rep.complete and len(rep.ran) == len(build_jobs(plan)) == 5
    part, rep1 = reproduce(plan, tmp_path / "out", tmp_path / "w", n_jobs=1, limit=2,
                           command="test", figures=False)
    assert len(rep1.ran) == 2 and part["example1"]["fixed"]["seeds"] == 0
    resumed, rep2 = reproduce(plan, tmp_path / "out", tmp_path / "w", n_jobs=1,
                              command="test", figures=False)
    assert sorted(rep2.skipped) == sorted(rep1.ran) and len(rep2.ran) == 3
    assert _stable(resumed) == _stable(full)
    assert _stable(json.loads((tmp_path / "out" / "summary.json").read_text())) == _stable(
        json.loads((tmp_path / "out_full" / "summary.json").read_text()))


def _stable(summary):
    """Without the provenance (commits and wall times differ between two runs)."""
    return {c: {m: {k: v for k, v in e.items() if k != "provenance"} for m, e in by.items()}
            for c, by in summary.items() if c != "schema"}


def test_satisfiable_mask_against_a_hand_answer():
    # G !a on the stop-capable car: satisfiable exactly outside a (the car can stand still);
    # a cell counts as in a when its centre is (labels from cell centres).
    cfg = load_config("experiments/example1.toml", {"task.formula": "G !a"})
    xs = np.array([[-2.75, -2.75, 0.0], [0.1, 0.2, 1.0], [-3.1, -3.3, 2.0], [4.0, 4.0, 0.0]])
    got = satisfiable_mask(cfg, xs, (8, 8, 4))
    # 8 cells over [-5, 5]: centres at ±0.625, ±1.875, ±3.125, ±4.375; a = [-3.5, -2]².
    assert got.tolist() == [False, True, False, True]
    cfg2 = load_config("experiments/example1.toml")
    assert satisfiable_mask(cfg2, xs, (8, 8, 4)).all()


def test_audit_job_records_the_certify_audit(tmp_path):
    from ltlcert.reproduce.report import _audit_summary

    plan = Plan(**{**TINY, "audit": True, "audit_grid": (6, 6, 4), "audit_gammas": (0.99,),
                   "audit_sweep_rg": False})
    jobs = [j for j in build_jobs(plan) if j.kind == "audit"]
    assert [j.id for j in jobs] == ["audit/example1"]
    assert run_jobs(jobs, tmp_path).ran == ["audit/example1"]
    res = load_result(tmp_path, "audit/example1")
    assert res["status"] == "ok" and res["result"]["r_gs"] == [50.0]
    a = _audit_summary(res)
    assert a["grid"] == [6, 6, 4] and 0.0 <= a["satisfiable_cells_fraction"] <= 1.0
    assert set(a["fail_initial"]) == {"50.0@0.99"}
    assert (tmp_path / "audit" / "example1" / "audit_example1.json").exists()


def test_progress_line_counts_jobs_and_estimates_the_time_left(tmp_path):
    from ltlcert.reproduce.runner import _Eta

    train = [Job(f"train/c/m/s{i}", "train", {"steps": 1000 * (i + 1), "n_seeds": 1})
             for i in range(3)]
    other = Job("evaluate/c/m/s0", "evaluate", {})
    _atomic_json(job_dir(tmp_path, train[0].id) / "done.json", {"key": "k", "wall_s": 60.0})
    eta = _Eta(tmp_path, [*train, other], {train[0].id}, n_jobs=2)
    # 60 s per 1000 steps: 120 s + 180 s left over 2 workers = 2.5 min; evaluate not timed.
    assert eta.line(train[1:] + [other], [], {}) == \
        "1/4 done, ~2 min left + 1 job(s) of a kind not timed yet"
    eta.learn(other, 600.0)
    assert eta.line(train[1:] + [other], [], {}) == "1/4 done, ~8 min left"
    # A running job counts with what is left of it: 180 s − 60 s elapsed.
    import time as _time

    started = {train[2].id: _time.perf_counter() - 60.0}
    assert eta.line([train[1]], [train[2]], started) == "1/4 done, ~2 min left"
