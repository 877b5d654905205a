"""The job graph: which jobs, their dependencies, keys and the paper's episode lengths."""

import pytest

from ltlcert.errors import ConfigError
from ltlcert.reproduce.jobs import Job, Plan, build_jobs, quick_plan, resolve_config, topological
from ltlcert.reproduce.tasks import certify_api, config_of


def _ids(jobs, kind):
    return sorted(j.id for j in jobs if j.kind == kind)


def test_graph_covers_configs_methods_seeds():
    jobs = build_jobs(Plan(configs=("example1", "example2"), seeds=2, steps=5000))
    assert _ids(jobs, "train") == sorted(
        f"train/{c}/{m}/s{s}" for c in ("example1", "example2") for m in ("fixed", "uniform")
        for s in (0, 1))
    assert _ids(jobs, "satisfiable") == ["satisfiable/example1", "satisfiable/example2"]
    by_id = {j.id: j for j in jobs}
    for j in jobs:
        if j.kind == "evaluate":
            assert j.deps == ("train" + j.id[len("evaluate"):],)
            assert j.params["run"] == by_id[j.deps[0]].params["run"]
            assert j.params["sets"]["eval"][0] == 30
            assert j.params["sets"]["tight"][0] == 1000
            assert j.params["horizon"] == 600
    n_extra = (2 if certify_api("audit_config") else 0) + (8 if certify_api("crossval") else 0)
    assert len(jobs) == 2 + 8 + 8 + n_extra
    assert [j.id for j in topological(jobs)] == [j.id for j in jobs]  # already ordered


def test_standard_method_keeps_the_papers_episode_lengths():
    jobs = {j.id: j for j in build_jobs(Plan(configs=("example2", "example1"), seeds=1))}
    steps_for = lambda jid, m: config_of(jobs[jid].params["config"]).episode.steps_for(m)  # noqa
    assert steps_for("train/example2/fixed/s0", "fixed") == 600
    assert steps_for("train/example2/uniform/s0", "uniform") == 200
    assert steps_for("train/example1/fixed/s0", "fixed") == 200
    assert jobs["train/example1/fixed/s0"].params["steps"] == 1_000_000
    assert config_of(jobs["train/example1/fixed/s0"].params["config"]).ddpg["threads"] == 1


def test_keys_follow_parameters_and_run_names_ignore_the_budget():
    a = {j.id: j for j in build_jobs(Plan(configs=("example1",), seeds=1, steps=1000))}
    b = {j.id: j for j in build_jobs(Plan(configs=("example1",), seeds=1, steps=2000))}
    c = {j.id: j for j in build_jobs(Plan(configs=("example1",), seeds=1, steps=1000,
                                          ddpg={"hidden": [32, 32]}))}
    t = "train/example1/uniform/s0"
    assert a[t].key != b[t].key and a[t].params["run"] == b[t].params["run"]
    assert a[t].params["run"] != c[t].params["run"]
    assert a["satisfiable/example1"].key == b["satisfiable/example1"].key
    assert len({j.key for j in a.values()}) == len(a)


def test_quick_plan_is_small_and_labelled():
    p = quick_plan()
    assert p.quick and p.seeds == 1 and p.steps <= 5000 and p.grid == (20, 20, 12)
    assert quick_plan(seeds=2, steps=None).seeds == 2


def test_bad_graphs_and_plans_are_rejected():
    with pytest.raises(ConfigError, match="cycle through a → b → a"):
        topological([Job("a", "noop", {}, ("b",)), Job("b", "noop", {}, ("a",))])
    with pytest.raises(ConfigError, match="depends on unknown job z"):
        topological([Job("a", "noop", {}, ("z",))])
    with pytest.raises(ConfigError, match="--seeds must be ≥ 1"):
        Plan(seeds=0)
    with pytest.raises(ConfigError, match="no experiments/nosuch.toml"):
        resolve_config("nosuch")


def test_seed_groups_put_the_remainder_first():
    from ltlcert.reproduce.jobs import seed_groups

    assert seed_groups(0, 3, 1) == [(0,), (1,), (2,)]
    assert seed_groups(0, 3, 2) == [(0,), (1, 2)]
    assert seed_groups(0, 3, 3) == [(0, 1, 2)]
    assert seed_groups(5, 4, 3) == [(5,), (6, 7, 8)]
    assert seed_groups(0, 2, 5) == [(0, 1)]
    for n in range(1, 9):
        for k in range(1, 5):
            flat = [s for g in seed_groups(2, n, k) for s in g]
            assert flat == list(range(2, 2 + n))


def test_batched_seeds_share_one_run_and_keep_one_seed_keys():
    single = {j.id: j for j in build_jobs(Plan(configs=("example1",), seeds=1))}
    plan = Plan(configs=("example1", "example2"), seeds=3, batch_seeds=3,
                batch_by_config={"example1": 2})
    jobs = {j.id: j for j in build_jobs(plan)}
    # example1 with K = 2: (0,) keeps the one-seed run's key, (1, 2) is one batched run.
    for m in ("fixed", "uniform"):
        for kind in ("train", "evaluate"):
            jid = f"{kind}/example1/{m}/s0"
            assert jobs[jid].key == single[jid].key
        t = jobs[f"train/example1/{m}/s1-2"]
        assert t.params["n_seeds"] == 2 and t.params["seed"] == 1
        assert "-s1-2-" in t.params["run"]
        for member, s in enumerate((1, 2)):
            e = jobs[f"evaluate/example1/{m}/s{s}"]
            assert e.deps == (t.id,) and e.params["run"] == t.params["run"]
            assert (e.params["member"], e.params["seed"], e.params["seed0"]) == (member, s, 1)
        t3 = jobs[f"train/example2/{m}/s0-2"]
        assert t3.params["n_seeds"] == 3
        assert {jobs[f"evaluate/example2/{m}/s{s}"].params["member"] for s in range(3)} == {
            0, 1, 2}
    assert not any(j.startswith("train/example1/fixed/s1/") for j in jobs)
    assert plan.batch_for("example2") == 3 and plan.batch_for("example1") == 2
    with pytest.raises(ConfigError, match="--batch-seeds example1: must be an integer ≥ 1"):
        Plan(batch_by_config={"example1": 0})


def test_batch_seeds_on_the_command_line():
    from ltlcert.cli import build_parser
    from ltlcert.commands.reproduce import command_line, plan_from_args

    args = build_parser().parse_args(["reproduce", "--batch-seeds", "3", "example1=2",
                                      "experiments/example2.toml=1"])
    plan = plan_from_args(args)
    assert plan.batch_seeds == 3 and dict(plan.batch_by_config) == {"example1": 2,
                                                                    "example2": 1}
    assert "--batch-seeds 3 example1=2 experiments/example2.toml=1" in command_line(args)
    bad = build_parser().parse_args(["reproduce", "--batch-seeds", "example1=two"])
    with pytest.raises(ConfigError, match="--batch-seeds 'example1=two'"):
        plan_from_args(bad)


@pytest.mark.parametrize("changes, message", [
    ({"seed0": -1}, r"--seed0 must lie in \[0, 2\*\*63 - seeds\], got -1"),
    ({"seed0": 2 ** 63 - 2, "seeds": 3}, r"--seed0 must lie in .*, got 9223372036854775806"),
    ({"horizon": -5}, r"--horizon must be ≥ 2, got -5"),
    ({"horizon": 0}, r"--horizon must be ≥ 2, got 0"),      # 0 is not "the config's"
    ({"horizon": 1}, r"--horizon must be ≥ 2, got 1"),
    ({"batch_seeds": 0}, r"^--batch-seeds: must be an integer ≥ 1, got 0$"),
])
def test_plan_rejects_bad_values_before_any_job(changes, message):
    with pytest.raises(ConfigError, match=message):
        Plan(**changes)
    with pytest.raises(ConfigError, match=message):
        quick_plan(**changes)


def test_default_horizon_is_the_configs_and_an_explicit_one_is_kept():
    def horizons(plan):
        return {j.params["horizon"] for j in build_jobs(plan) if j.kind == "evaluate"}

    assert horizons(Plan(configs=("example1",), seeds=1)) == {600}
    assert horizons(Plan(configs=("example1",), seeds=1, horizon=2)) == {2}


@pytest.mark.parametrize("argv, message", [
    (["--jobs", "0"], "--jobs must be ≥ 1, got 0"),
    (["--jobs", "-2"], "--jobs must be ≥ 1, got -2"),
    (["--seed0", "-1"], "--seed0 must lie in"),
    (["--horizon", "0"], "--horizon must be ≥ 2, got 0"),
    (["--horizon", "-5"], "--horizon must be ≥ 2, got -5"),
])
def test_reproduce_cli_rejects_bad_numbers_up_front(tmp_path, capsys, argv, message):
    from ltlcert.cli import main

    assert main(["reproduce", "--configs", "example1", "--work", str(tmp_path / "w"),
                 "--dry-run", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1


@pytest.mark.parametrize("flag", ["--out", "--work"])
def test_reproduce_refuses_a_file_as_output_directory(tmp_path, capsys, flag):
    from ltlcert.cli import main

    f = tmp_path / "file"
    f.write_text("")
    other = "--work" if flag == "--out" else "--out"
    # A tiny budget, so that a regression fails fast instead of training for hours.
    tiny = ["--quick", "--configs", "example1", "--steps", "20", "--n-eval", "1",
            "--n-large", "1", "--horizon", "2", "--grid", "2x2x2", "--jobs", "1",
            "--no-audit", "--no-crossval", "--set", "hidden=[4]", "--set", "learning_starts=5"]
    for dry in ([], ["--dry-run"]):
        assert main(["reproduce", *tiny, flag, str(f), other, str(tmp_path / "d"), *dry]) == 2
        err = capsys.readouterr().err
        assert f"{flag} {f}: {f} is a file, not a directory" in err
    assert f.read_text() == "" and not (tmp_path / "d" / "jobs").exists()


def test_set_takes_dotted_experiment_keys_and_bare_ddpg_keys():
    """--set reward.kind=potential enters every job's config (new keys); bare keys stay
    [ddpg] overrides; without dotted keys the jobs are exactly the old ones."""
    from ltlcert.cli import build_parser
    from ltlcert.commands.reproduce import command_line, plan_from_args

    argv = ["reproduce", "--configs", "example3_case1", "example5_patrol", "--set",
            "reward.kind=potential", "--set", "episode.on_regress=ignore", "--set",
            "hidden=[64,64]"]
    args = build_parser().parse_args(argv)
    plan = plan_from_args(args)
    assert dict(plan.overrides) == {"reward.kind": "potential", "episode.on_regress": "ignore"}
    assert dict(plan.ddpg) == {"hidden": [64, 64]}
    assert "--set reward.kind=potential" in command_line(args)
    jobs = {j.id: j for j in build_jobs(plan)}
    tr = jobs["train/example3_case1/uniform/s0"].params["config"]
    assert tr["reward"]["kind"] == "potential" and "on_regress" not in tr["episode"]  # default
    assert "train/example5_patrol/fixed/s0" in jobs and "audit/example5_patrol" in jobs
    old = {j.id: j.key for j in build_jobs(Plan(configs=("example3_case1",), seeds=3))}
    again = plan_from_args(build_parser().parse_args(["reproduce", "--configs",
                                                      "example3_case1"]))
    assert {j.id: j.key for j in build_jobs(again)} == old
    assert jobs["train/example3_case1/uniform/s0"].key != old["train/example3_case1/uniform/s0"]
    bad = build_parser().parse_args(["reproduce", "--set", "reward.kind=potential"])
    with pytest.raises(ConfigError, match="episode.on_regress"):
        build_jobs(plan_from_args(bad))     # example3_case1 has on_regress = "trap"


def test_record_version_4_only_for_recurrence_tasks():
    # The paper's co-safety configs keep version 2 (their committed records keep their keys);
    # the patrol's traces span the horizon (3) and succeed on >= 3 rounds (4): new jobs.
    jobs = build_jobs(Plan(configs=("example1", "example5_patrol"), seeds=1))
    versions = {j.id: j.params["record_version"] for j in jobs if j.kind == "evaluate"}
    assert versions == {"evaluate/example1/fixed/s0": 2, "evaluate/example1/uniform/s0": 2,
                        "evaluate/example5_patrol/fixed/s0": 4,
                        "evaluate/example5_patrol/uniform/s0": 4}


def test_only_selects_matching_jobs_and_their_dependencies():
    from ltlcert.reproduce.pipeline import select_jobs

    plan = Plan(seeds=6, batch_seeds=3, batch_by_config={"example1": (1, 2, 3)})
    jobs = build_jobs(plan)
    sel = [j.id for j in select_jobs(jobs, ["evaluate/example1/uniform/s[12]"])]
    assert sel == ["train/example1/uniform/s1-2", "evaluate/example1/uniform/s1",
                   "evaluate/example1/uniform/s2"]
    both = {j.id for j in select_jobs(jobs, ["evaluate/example2/*/s0", "audit/example1"])}
    assert {"evaluate/example2/fixed/s0", "train/example2/fixed/s0-2", "audit/example1"} <= both
    assert not any(i.startswith("train/example1") for i in both)
    order = [j.id for j in jobs]
    assert [order.index(i) for i in sel] == sorted(order.index(i) for i in sel)


def test_only_naming_no_job_is_refused():
    from ltlcert.errors import ConfigError
    from ltlcert.reproduce.pipeline import select_jobs

    with pytest.raises(ConfigError, match="'evaluate/nope/\\*' matches no job"):
        select_jobs(build_jobs(Plan()), ["evaluate/nope/*"])


def test_a_flushed_group_changes_its_own_jobs_only():
    plain = {j.id: j for j in build_jobs(Plan(configs=("example1",), seeds=6, batch_seeds=3))}
    plan = Plan(configs=("example1",), seeds=6, batch_seeds=3,
                flushed_groups=("example1/uniform/s3-5",))
    jobs = {j.id: j for j in build_jobs(plan)}
    assert jobs.keys() == plain.keys()
    group = {"train/example1/uniform/s3-5", "crossval/example1/uniform/s3-5"} | {
        f"evaluate/example1/uniform/s{s}" for s in (3, 4, 5)}
    for jid, j in jobs.items():
        assert (j.key != plain[jid].key) == (jid in group), jid
        assert bool(j.params.get("config", {}).get("ddpg", {}).get("flush_denormals")) == (
            jid in group and j.kind != "crossval"), jid
    t = jobs["train/example1/uniform/s3-5"]
    assert t.params["run"] != plain[t.id].params["run"]     # its own run directory
    assert jobs["crossval/example1/uniform/s3-5"].params["run"] == t.params["run"]


def test_a_flushed_group_that_the_plan_lacks_is_refused():
    with pytest.raises(ConfigError, match=r"--flush-group example1/uniform/s1-2: the plan has "
                                          r"no such training group .*example1/uniform/s0-2"):
        build_jobs(Plan(configs=("example1",), seeds=3, batch_seeds=3,
                        flushed_groups=("example1/uniform/s1-2",)))


def test_flush_group_on_the_command_line():
    from ltlcert.cli import build_parser
    from ltlcert.commands.reproduce import command_line, plan_from_args

    args = build_parser().parse_args(["reproduce", "--seeds", "6", "--batch-seeds", "3",
                                      "--flush-group", "example1/fixed/s3-5",
                                      "--flush-group", "example2/uniform/s0-2"])
    assert plan_from_args(args).flushed_groups == ("example1/fixed/s3-5",
                                                   "example2/uniform/s0-2")
    assert command_line(args).endswith(
        "--flush-group example1/fixed/s3-5 --flush-group example2/uniform/s0-2")
