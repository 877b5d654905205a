"""The committed evidence: a report regenerated from the archive alone is the same file, and a
committed policy re-evaluates to its committed record (issue: "A reproduction anyone can
regenerate, check and trust")."""

import json
import shutil

import numpy as np
import pytest

from ltlcert.cli import main
from ltlcert.reproduce.manifest import write_manifest
from ltlcert.rl.train import load_agent

PLAN = ["--configs", "example1", "--seeds", "2", "--batch-seeds", "2", "--steps", "300",
        "--n-eval", "5", "--n-large", "7", "--horizon", "30", "--grid", "6x6x4",
        "--set", "hidden=[8,8]", "--set", "learning_starts=100", "--set", "batch_size=16",
        "--no-audit", "--no-crossval", "--jobs", "1"]


@pytest.fixture(scope="module")
def reproduction(tmp_path_factory):
    root = tmp_path_factory.mktemp("repro")
    assert main(["reproduce", *PLAN, "--out", str(root / "out"),
                 "--work", str(root / "work")]) == 0
    return root


def test_report_only_from_the_archive_alone_is_byte_identical(reproduction, tmp_path):
    fresh = tmp_path / "clone"
    shutil.copytree(reproduction / "out", fresh)     # what a clone has: out/ with archive/
    for name in ("tables.md", "summary.json"):
        (fresh / name).unlink()
    assert main(["reproduce", *PLAN, "--report-only", "--out", str(fresh),
                 "--work", str(tmp_path / "empty-work")]) == 0
    for name in ("tables.md", "summary.json"):
        assert (fresh / name).read_bytes() == (reproduction / "out" / name).read_bytes(), name
    # Nothing was trained or evaluated again: every job came from the archive.
    run = json.loads((fresh / "run.json").read_text())
    assert run["jobs"]["blocked"] == [] and run["jobs"]["ran"] == 0


def test_archive_holds_policies_records_and_curves(reproduction):
    archive = reproduction / "out" / "archive"
    runs = sorted((archive / "runs").iterdir())
    assert len(runs) == 2                             # fixed and uniform, 2 seeds each
    for run in runs:
        assert {p.name for p in run.iterdir()} == {"config.json", "policy.npz", "progress.csv",
                                                   "learning.csv", "diagnostics.csv",
                                                   "stages.csv"}
        assert not (run / "checkpoint.pt").exists()
    rec = json.loads((archive / "jobs/evaluate/example1/uniform/s1/result.json").read_text())
    assert set(rec["eval"]) == {"success", "first_accept", "trapped", "final_q"}
    assert len(rec["tight"]["success"]) == 7
    train = json.loads((archive / "jobs/train/example1/uniform/s0-1/result.json").read_text())
    for key in ("git_commit", "git_dirty", "cpu", "versions", "wall_s", "cpu_s"):
        assert key in train, key


def test_stages_csv_counts_the_training_episodes_by_start_state(reproduction, tmp_path):
    """stages.csv against a direct count of curves.csv (one loop over episodes), and written
    for a run that was exported before stages.csv existed, leaving its other files alone."""
    from ltlcert.cli import build_parser
    from ltlcert.commands.reproduce import plan_from_args
    from ltlcert.reproduce.archive import export_archive
    from ltlcert.reproduce.jobs import build_jobs
    from ltlcert.rl.curves import read_csv_rows

    archive = reproduction / "out" / "archive"
    for run in sorted((archive / "runs").iterdir()):
        curves = read_csv_rows(reproduction / "work" / "runs" / run.name / "curves.csv")
        steps = json.loads((run / "config.json").read_text())["steps"]
        want: dict = {}
        for r in curves:
            b = min(max(-(-int(r["step"]) * 10 // steps) - 1, 0), 9)   # ceil(10 step/S) − 1
            key = (int(r["member"]), int(r["q_init"]), b)
            n, k = want.get(key, (0, 0))
            want[key] = (n + 1, k + int(r["success"]))
        rows = read_csv_rows(run / "stages.csv")
        got = {(int(r["member"]), int(r["q_init"]), i % 10): (int(r["episodes"]),
                                                              int(r["successes"]))
               for i, r in enumerate(rows)}
        assert {k: v for k, v in got.items() if v[0]} == want
        assert sum(n for n, _ in got.values()) == len(curves)
    copy = tmp_path / "archive"
    shutil.copytree(archive, copy)
    run = next((copy / "runs").iterdir())
    (run / "stages.csv").unlink()
    before = {p.name: p.read_bytes() for p in run.iterdir()}
    jobs = build_jobs(plan_from_args(build_parser().parse_args(["reproduce", *PLAN])))
    export_archive(jobs, reproduction / "work", copy, {j.id for j in jobs})
    assert (run / "stages.csv").read_bytes() == (archive / "runs" / run.name /
                                                 "stages.csv").read_bytes()
    assert {p.name: p.read_bytes() for p in run.iterdir() if p.name != "stages.csv"} == before


def test_committed_policy_computes_what_the_checkpoint_computes(reproduction):
    work_run = next((reproduction / "work" / "runs").glob("example1-uniform-*"))
    policy = reproduction / "out" / "archive" / "runs" / work_run.name
    full, _ = load_agent(work_run)
    small, meta = load_agent(policy / "policy.npz")
    assert meta["n_seeds"] == 2 and small.n_members == 2
    obs = np.random.default_rng(0).normal(size=(2, 50, full.obs_dim)).astype(np.float32)
    import torch

    x = torch.from_numpy(obs)
    assert torch.equal(full.act(x), small.act(x))
    assert torch.equal(full.value(x), small.value(x))


@pytest.mark.parametrize("set_name, n, seed_offset", [("eval", 5, 0), ("tight", 7, 1)])
def test_evaluate_of_a_committed_policy_reproduces_its_record(reproduction, capsys, set_name,
                                                              n, seed_offset):
    archive = reproduction / "out" / "archive"
    policy = next((archive / "runs").glob("example1-uniform-*"))
    before = sorted(p.name for p in policy.iterdir())
    capsys.readouterr()
    assert main(["evaluate", str(policy), "--initial-states", str(n), "--horizon", "30",
                 "--state-seed", str(0 + seed_offset), "--records", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert sorted(p.name for p in policy.iterdir()) == before      # nothing written into it
    for k, rec in enumerate(out["records"]):
        job = json.loads((archive / f"jobs/evaluate/example1/uniform/s{k}/result.json"
                          ).read_text())
        assert rec["seed"] == k
        assert {key: rec[key] for key in job[set_name]} == job[set_name]


def test_a_damaged_policy_file_is_a_clear_error(reproduction, tmp_path, capsys):
    policy = next((reproduction / "out" / "archive" / "runs").glob("example1-fixed-*"))
    bad = tmp_path / "bad"
    shutil.copytree(policy, bad)
    (bad / "policy.npz").write_bytes(b"not a zip file")
    assert main(["evaluate", str(bad)]) == 2
    assert "policy.npz: not a readable policy file" in capsys.readouterr().err


def test_demo_resimulates_the_committed_policies(reproduction, tmp_path, capsys):
    archive = reproduction / "out" / "archive"
    capsys.readouterr()
    assert main(["demo", "--archive", str(archive), "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "4 committed seed(s) of 2 run(s) simulated again" in text
    summary = json.loads((reproduction / "out" / "summary.json").read_text())["example1"]
    for method, name in (("fixed", "standard (fixed q₀)"), ("uniform", "ours (uniform q_init)")):
        rates = ", ".join(f"{100 * r:.1f}" for r in summary[method]["success_per_seed"])
        assert f"| example1 | {name} | 2 | {rates} |" in text
    assert (tmp_path / "figure1_trajectories.png").stat().st_size > 1000


def _tampered_archive(reproduction, tmp_path):
    """A copy of the archive whose record of example1/fixed/s1 has state 3's first accepting
    step moved."""
    archive = tmp_path / "archive"
    shutil.copytree(reproduction / "out" / "archive", archive)
    path = archive / "jobs/evaluate/example1/fixed/s1/result.json"
    rec = json.loads(path.read_text())
    rec["eval"]["first_accept"][3] += 1 if rec["eval"]["first_accept"][3] >= 0 else 7
    path.write_text(json.dumps(rec))
    write_manifest(archive)      # as if committed so: what re-simulation must catch
    return archive


def test_a_record_that_does_not_reproduce_is_an_error(reproduction, tmp_path, capsys):
    archive = _tampered_archive(reproduction, tmp_path)
    assert main(["demo", "--archive", str(archive), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "evaluate/example1/fixed/s1: the committed policy does not reproduce its record: " \
           "eval state 3, first_accept" in err


def test_a_record_made_on_another_cpu_is_compared_not_held_to_equality(reproduction, tmp_path,
                                                                        capsys):
    """float32 kernels round differently across instruction sets: a record whose run was
    trained on another CPU model is counted state by state and reported, not an error; the
    same tampered record made on this CPU model is the error of the test above."""
    archive = _tampered_archive(reproduction, tmp_path)
    (train,) = archive.glob("jobs/train/example1/fixed/*/result.json")
    job = json.loads(train.read_text())
    job["cpu"] = "Some Other CPU"
    train.write_text(json.dumps(job))
    write_manifest(archive)
    capsys.readouterr()
    assert main(["demo", "--archive", str(archive), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "each of the 2 recorded on this CPU model equals its committed record" in out
    assert ("2 were recorded on another CPU model (Some Other CPU)" in out
            and "1 of their 10 states differ in some outcome" in out
            and "in 1 seed(s): example1/fixed/s1 (1)" in out), out


def _landing(reproduction, tmp_path):
    """Copies of the reproduction's work and out directories, as a landing sees them, and
    the uniform run's directory in each."""
    work, out = tmp_path / "work", tmp_path / "out"
    shutil.copytree(reproduction / "work", work)
    shutil.copytree(reproduction / "out", out)
    run = next((work / "runs").glob("example1-uniform-*"))
    return work, out, run, out / "archive" / "runs" / run.name


def _report_only(work, out):
    assert main(["reproduce", *PLAN, "--report-only", "--work", str(work),
                 "--out", str(out)]) == 0


def test_a_retrain_under_way_leaves_the_archived_policy(reproduction, tmp_path):
    """A landing while a finished job's run is being retrained (its done-marker imported from
    the archive, its checkpoint short of its steps) exported that partial checkpoint as the
    policy (found in the penalize ablation, fixed by 19cfb05, where the archive had the
    records but had lost the policy); the checkpoint is not the result, so nothing of it is exported, and an archived policy stays."""
    import torch

    work, out, run, dst = _landing(reproduction, tmp_path)
    state = torch.load(run / "checkpoint.pt", weights_only=True)
    state["loop"]["t"] = 100                            # of the run's 300 steps
    state["agent"]["actors"] = state["agent"]["actors"] + 1.0
    torch.save(state, run / "checkpoint.pt")
    before = {p.name: p.read_bytes() for p in dst.iterdir()}
    _report_only(work, out)
    assert {p.name: p.read_bytes() for p in dst.iterdir()} == before
    shutil.rmtree(dst)                                  # records without their policy
    write_manifest(out / "archive")
    _report_only(work, out)
    assert not dst.exists()


def test_an_archived_policy_that_is_not_the_final_checkpoint_is_exported_again(
        reproduction, tmp_path):
    """The run's config.json is the same at every checkpoint, so it cannot say whether the
    archived policy is the final one: the arrays are compared."""
    import torch

    from ltlcert.rl.policy import export_policy, is_exported

    work, out, run, dst = _landing(reproduction, tmp_path)
    stale, meta = load_agent(dst)
    with torch.no_grad():
        stale.actor.weights[0].add_(1.0)
    export_policy(stale, meta, dst)
    (dst / "progress.csv").write_text("stale\n")
    write_manifest(out / "archive")
    final, _ = load_agent(run)
    assert not is_exported(final, meta, dst)
    _report_only(work, out)
    assert is_exported(final, meta, dst)
    assert (dst / "progress.csv").read_bytes() == (run / "progress.csv").read_bytes()


def test_archived_job_files_are_in_the_record_layout_whatever_the_work_dir_holds(reproduction,
                                                                                tmp_path):
    """The archive's job files are dumps_record's layout (lists on one line), also when the
    work directory was written by an older version with indent=1; re-exporting the same
    content rewrites nothing."""
    from ltlcert.cli import build_parser
    from ltlcert.commands.reproduce import plan_from_args
    from ltlcert.outputs import dumps_record
    from ltlcert.reproduce.archive import export_archive
    from ltlcert.reproduce.jobs import build_jobs

    archive = reproduction / "out" / "archive"
    for path in (archive / "jobs").rglob("*.json"):
        assert path.read_text() == dumps_record(json.loads(path.read_text())) + "\n", path
    work, copy = tmp_path / "work", tmp_path / "archive"
    shutil.copytree(reproduction / "work" / "jobs", work / "jobs")
    shutil.copytree(archive, copy)
    for path in (work / "jobs").rglob("*.json"):        # what an older version wrote
        path.write_text(json.dumps(json.loads(path.read_text()), indent=1, sort_keys=True))
    jobs = build_jobs(plan_from_args(build_parser().parse_args(["reproduce", *PLAN])))
    assert export_archive(jobs, work, copy, {j.id for j in jobs}) == []
    rec = next((work / "jobs" / "evaluate").rglob("result.json"))
    rel = rec.relative_to(work)
    data = json.loads(rec.read_text())
    data["eval"]["success"][0] = 1 - data["eval"]["success"][0]
    rec.write_text(json.dumps(data, indent=1))
    # the changed record, and the manifest regenerated after it
    assert export_archive(jobs, work, copy, {j.id for j in jobs}) == [copy / rel,
                                                                      copy / "SHA256SUMS"]
    assert (copy / rel).read_text() == dumps_record(data) + "\n"


def test_a_shared_work_dir_holding_another_reports_job_does_not_hide_the_archived_one(
        reproduction, tmp_path):
    # Two reports share the default work dir: the first leaves its jobs there under the same
    # ids and other keys. The second report's archived jobs must still reach its tables.
    work = tmp_path / "shared-work"
    shutil.copytree(reproduction / "work", work)
    stale = work / "jobs/train/example1/uniform/s0-1/done.json"
    record = json.loads(stale.read_text())
    stale.write_text(json.dumps({**record, "key": "0" * 16}))
    fresh = tmp_path / "report"
    shutil.copytree(reproduction / "out", fresh)
    assert main(["reproduce", *PLAN, "--report-only", "--out", str(fresh),
                 "--work", str(work)]) == 0
    run = json.loads((fresh / "run.json").read_text())
    assert run["jobs"]["blocked"] == []
    assert (fresh / "tables.md").read_bytes() == (reproduction / "out/tables.md").read_bytes()
