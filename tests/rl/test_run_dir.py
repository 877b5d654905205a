"""Run directories: one writer at a time, outputs that survive a kill at any write, and only
keys that change results decide whether a checkpoint is resumed (issue 15 item 3)."""

import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import torch

from ltlcert.cli import main
from ltlcert.config import config_from_dict
from ltlcert.errors import ConfigError, DirectoryLockedError, TrainingError
from ltlcert.outputs import LOCK_NAME, atomic_write_text, locked_dir, remove_temp_files
from ltlcert.rl import train as T
from ltlcert.rl.train import RESUME_IGNORES, train

ROOT = Path(__file__).resolve().parents[2]
STEPS = 60
TABLES = ("curves.csv", "diagnostics.csv", "progress.csv")


def _cfg(**ddpg):
    return config_from_dict({
        "name": "tiny", "task": {"formula": "F(a & F b)"},
        "workspace": {"bounds": [-5, 5, -5, 5],
                      "regions": {"a": [-3.5, -2, -3.5, -2], "b": [2, 3.5, 2, 3.5]}},
        "episode": {"max_steps": 15}, "evaluation": {"n_initial": 2, "horizon": 10},
        "ddpg": {"hidden": [8, 8], "learning_starts": 10, "batch_size": 8, "buffer_size": 60,
                 "checkpoint_every": 20, **ddpg}})


def _train(out, **kw):
    return train(_cfg(**kw.pop("ddpg", {})), "uniform", STEPS, 0, out, progress_every=30, **kw)


def _equal(a, b) -> bool:
    """Checkpoint contents (nested dicts/lists of tensors and numbers) are identical."""
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(
            _equal(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b))
    return a == b


def _numbers_of(config: Path) -> dict:
    """config.json less the provenance of the segments (wall times, how many segments)."""
    return {k: v for k, v in json.loads(config.read_text()).items()
            if k not in ("segments", "totals")}


def _assert_same_run(ref: Path, d: Path) -> None:
    for name in TABLES:
        assert (d / name).read_text() == (ref / name).read_text(), name
    assert _equal(torch.load(ref / "checkpoint.pt", weights_only=True),
                  torch.load(d / "checkpoint.pt", weights_only=True))
    assert _numbers_of(d / "config.json") == _numbers_of(ref / "config.json")
    assert not [p.name for p in d.iterdir() if ".tmp" in p.name]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run, and the number of files it writes (every write is an
    os.replace of atomic_file)."""
    d = tmp_path_factory.mktemp("ref") / "run"
    calls = []
    real = os.replace
    os.replace = lambda src, dst: (calls.append(Path(dst).name), real(src, dst))[1]
    try:
        _train(d)
    finally:
        os.replace = real
    return d, calls


class _Killed(BaseException):
    """Stands for SIGKILL: nothing of train() may catch it."""


def test_a_kill_at_any_write_then_resume_equals_the_uninterrupted_run(tmp_path, reference,
                                                                     monkeypatch):
    # Kill injection: the k-th os.replace (the last act of every atomic write: config.json,
    # the three CSVs, checkpoint.pt) either never happens (killed while writing: the target
    # keeps its old content) or happens and the process dies right after. Each partial
    # directory is resumed by a plain second `train` and must equal the uninterrupted run.
    ref, calls = reference
    assert sorted(set(calls)) == sorted({"config.json", "checkpoint.pt", *TABLES})
    real = os.replace
    for k in range(len(calls)):
        for after in (False, True):
            d = tmp_path / f"k{k}-{int(after)}"
            count = iter(range(len(calls)))

            def replace(src, dst, k=k, after=after, count=count):
                if next(count) == k:
                    if after:
                        real(src, dst)
                    raise _Killed
                real(src, dst)

            monkeypatch.setattr(os, "replace", replace)
            with pytest.raises(_Killed):
                _train(d)
            monkeypatch.setattr(os, "replace", real)
            _train(d)
            _assert_same_run(ref, d)


_KILL_DURING_SAVE = textwrap.dedent("""
    import os, sys, torch
    from ltlcert.rl import train as T
    sys.path.insert(0, {tests!r})
    from test_run_dir import _train

    real, n = torch.save, [0]
    def save(obj, f):
        n[0] += 1
        if n[0] == {k}:                     # half of the k-th checkpoint is on disk: die
            with open(f, "wb") as fh:
                fh.write(b"PK\\x03\\x04 half a zip")
            os._exit(9)
        real(obj, f)
    torch.save = save
    _train(sys.argv[1])
""")


@pytest.mark.parametrize("k", [2])
def test_a_process_killed_inside_a_checkpoint_write_leaves_no_temp_file(tmp_path, reference,
                                                                       k):
    d = tmp_path / "run"
    script = _KILL_DURING_SAVE.format(tests=str(Path(__file__).parent), k=k)
    out = subprocess.run([sys.executable, "-c", script, str(d)], env=_env(), timeout=120,
                         capture_output=True, text=True)
    assert out.returncode == 9, out.stderr
    orphans = [p.name for p in d.iterdir() if ".tmp" in p.name]
    assert len(orphans) == 1 and orphans[0].startswith(".checkpoint.pt.")
    _train(d)                                    # the lock clears it, the run resumes
    _assert_same_run(reference[0], d)


def _env():
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def _hold_lock(path: Path) -> subprocess.Popen:
    """A process that holds ``path``'s lock until killed (it does not import torch)."""
    code = ("import sys, time; from ltlcert.outputs import locked_dir\n"
            "with locked_dir(sys.argv[1], 'run directory'):\n"
            "    print('locked', flush=True); time.sleep(120)")
    p = subprocess.Popen([sys.executable, "-c", code, str(path)], env=_env(),
                         stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "locked"
    return p


def test_a_second_writer_is_refused_naming_the_holder(tmp_path, capsys):
    d = tmp_path / "run"
    holder = _hold_lock(d)
    try:
        with pytest.raises(DirectoryLockedError, match=rf"run directory .*run is in use by "
                                                        rf"another ltlcert process \(pid "
                                                        rf"{holder.pid}\)") as e:
            _train(d)
        assert e.value.pid == holder.pid
        assert not (d / "config.json").exists()        # refused before writing anything
        cfg = tmp_path / "c.json"
        cfg.write_text(json.dumps(_cfg().to_dict()))
        assert main(["train", str(cfg), "--steps", "20", "--out", str(d),
                     "--no-progress"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and f"(pid {holder.pid})" in err
        assert "Traceback" not in err
    finally:
        holder.kill()
        holder.wait()


def test_a_lock_left_by_a_killed_process_does_not_block(tmp_path):
    d = tmp_path / "run"
    holder = _hold_lock(d)
    (d / ".checkpoint.pt.abcd1234.tmp.pt").write_bytes(b"left by a kill")
    (d / ".notes.tmp").write_text("not ours: kept")
    holder.send_signal(signal.SIGKILL)
    holder.wait()
    assert (d / LOCK_NAME).read_text().strip() == str(holder.pid)    # the file stays
    with locked_dir(d) as p:                                          # the lock does not
        assert (p / LOCK_NAME).read_text().strip() == str(os.getpid())
        assert sorted(q.name for q in p.iterdir()) == [".ltlcert.lock", ".notes.tmp"]


def test_the_lock_is_reentrant_in_one_process_and_released_after(tmp_path):
    with locked_dir(tmp_path / "d") as p:
        with locked_dir(tmp_path / "d"):                  # e.g. reproduce running inline
            pass
        code = ("import sys; from ltlcert.outputs import locked_dir\n"
                "try:\n    locked_dir(sys.argv[1]).__enter__()\n"
                "except Exception as e:\n    print(type(e).__name__)")
        out = subprocess.run([sys.executable, "-c", code, str(p)], env=_env(),
                             capture_output=True, text=True, timeout=60)
        assert out.stdout.strip() == "DirectoryLockedError"    # still held after the inner
    out = subprocess.run([sys.executable, "-c", code, str(p)], env=_env(),
                         capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == ""


def test_remove_temp_files_matches_only_the_atomic_writers_names(tmp_path):
    names = [".curves.csv.a1b2_c3d.tmp.csv", ".config.json.zzzzzzzz.tmp.json",
             ".fig.png.0123abcd.tmp.png", ".x.abcdefgh.tmp"]
    kept = ["curves.csv", ".curves.csv.short.tmp.csv", "a.tmp", ".hidden"]
    for n in names + kept:
        (tmp_path / n).write_text("")
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / names[0]).write_text("")
    assert sorted(p.name for p in remove_temp_files(tmp_path)) == sorted(names)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(kept + ["sub"])
    assert [p.name for p in remove_temp_files(tmp_path, recursive=True)] == [names[0]]


def test_only_keys_that_change_results_block_a_resume(tmp_path, reference):
    d = tmp_path / "run"
    train(_cfg(), "uniform", 40, 0, d, progress_every=30)
    # Another checkpoint interval, thread count, name and description: resumed, and the
    # result is the uninterrupted run's.
    cfg = _cfg(checkpoint_every=7, threads=2).to_dict()
    cfg.update(name="renamed", description="changed")
    res = train(config_from_dict(cfg), "uniform", STEPS, 0, d, progress_every=30)
    assert res.steps == STEPS
    for name in TABLES:
        assert (d / name).read_text() == (reference[0] / name).read_text()
    meta = json.loads((d / "config.json").read_text())
    assert meta["ddpg"]["checkpoint_every"] == 7          # config.json says what now holds
    for key, value, message in [("gamma", 0.9, r"ddpg\.gamma"),
                                ("batch_size", 4, r"ddpg\.batch_size")]:
        with pytest.raises(TrainingError, match=message):
            _train(d, ddpg={key: value})
    other = _cfg().to_dict()
    other["evaluation"]["horizon"] = 12                  # progress.csv depends on it
    with pytest.raises(TrainingError, match=r"experiment\.evaluation\.horizon"):
        train(config_from_dict(other), "uniform", STEPS + 20, 0, d, progress_every=30)


def test_evaluate_with_writes_takes_the_lock(tmp_path, reference, capsys):
    d = tmp_path / "run"
    _train(d)
    holder = _hold_lock(d)
    try:
        assert main(["evaluate", str(d), "--initial-states", "2", "--horizon", "4"]) == 2
        assert f"(pid {holder.pid}); wait for it to finish, or evaluate with --no-write" \
            in capsys.readouterr().err
        assert not (d / "evaluation.json").exists()
        assert main(["evaluate", str(d), "--initial-states", "2", "--horizon", "4",
                     "--no-write", "--json"]) == 0               # reading needs no lock
        printed = json.loads(capsys.readouterr().out)
        assert printed["pooled"]["n"] == 2 and printed["schema"] == "ltlcert.evaluation/1"
        assert not (d / "evaluation.json").exists()
    finally:
        holder.kill()
        holder.wait()
    assert main(["evaluate", str(d), "--initial-states", "2", "--horizon", "4"]) == 0
    assert json.loads((d / "evaluation.json").read_text())["schema"] == "ltlcert.evaluation/1"
    assert json.loads((d / "config.json").read_text())["schema"] == "ltlcert.run_config/1"


def test_reproduce_locks_its_work_directory(tmp_path, capsys):
    work = tmp_path / "work"
    holder = _hold_lock(work)
    try:
        assert main(["reproduce", "--quick", "--configs", "example1", "--work", str(work),
                     "--out", str(tmp_path / "out"), "--report-only"]) == 2
        err = capsys.readouterr().err
        assert f"--work {work} is in use by another ltlcert process (pid {holder.pid})" in err
        # A dry run only reads: no lock needed.
        assert main(["reproduce", "--quick", "--configs", "example1", "--work", str(work),
                     "--dry-run"]) == 0
    finally:
        holder.kill()
        holder.wait()
    atomic_write_text(work / "x.txt", "")            # (the directory is usable again)


# -- issue 29, items 5 and 14: the thread cap, and the provenance of a run's segments --------
def test_threads_beyond_the_cpu_count_are_refused_before_the_run_starts(tmp_path, capsys):
    out = tmp_path / "run"
    with pytest.raises(ConfigError, match=r"ddpg\.threads = 1000000 exceeds this machine's"):
        train(_cfg(threads=1_000_000), "uniform", 30, 0, out)    # exit 139 before the fix
    assert not out.exists()
    cfg = tmp_path / "c.toml"
    cfg.write_text('name = "prov"\n[task]\nformula = "F a"\n[workspace]\nbounds = [-5, 5, -5, 5]'
                   '\n[workspace.regions]\na = [-1, 1, -1, 1]\n')
    assert main(["train", str(cfg), "--steps", "10", "--out", str(tmp_path / "r2"),
                 "--set", f"ddpg.threads={10 * (os.cpu_count() or 1)}"]) == 2
    assert "ddpg.threads" in capsys.readouterr().err


def test_a_resumed_run_records_every_segment(tmp_path, monkeypatch):
    out = tmp_path / "run"
    monkeypatch.setattr(T, "run_metadata", lambda: {
        "versions": {"ltlcert": "x"}, "git_commit": "aaaa", "git_dirty": False,
        "platform": "p", "cpu": "CPU A"})
    train(_cfg(), "uniform", 40, 0, out)
    first = json.loads((out / "config.json").read_text())
    assert [(s["git_commit"], s["steps_from"], s["steps_to"]) for s in first["segments"]] == \
        [("aaaa", 0, 40)]
    monkeypatch.setattr(T, "run_metadata", lambda: {
        "versions": {"ltlcert": "y"}, "git_commit": "bbbb", "git_dirty": True,
        "platform": "p", "cpu": "CPU B"})
    train(_cfg(checkpoint_every=10), "uniform", 70, 0, out)     # a larger budget: resumes
    meta = json.loads((out / "config.json").read_text())
    # Before the fix the resume rewrote config.json with commit bbbb and CPU B only.
    assert meta["git_commit"] == "aaaa" and meta["cpu"] == "CPU A"        # where it started
    assert [(s["git_commit"], s["cpu"], s["steps_from"], s["steps_to"])
            for s in meta["segments"]] == [("aaaa", "CPU A", 0, 40), ("bbbb", "CPU B", 40, 70)]
    assert meta["segments"][0] == first["segments"][0]                    # kept as it was
    assert meta["totals"]["segments"] == 2 and meta["totals"]["steps"] == 70
    assert meta["totals"]["wall_s"] == pytest.approx(sum(s["wall_s"] for s in meta["segments"]),
                                                     abs=0.02)
    assert ("segments",) in RESUME_IGNORES and ("totals",) in RESUME_IGNORES


def test_a_run_from_before_segments_resumes_with_its_start_as_a_segment(tmp_path):
    out = tmp_path / "run"
    train(_cfg(), "uniform", 40, 0, out)
    old = json.loads((out / "config.json").read_text())
    for key in ("segments", "totals"):
        del old[key]
    old["git_commit"] = "0ld"
    (out / "config.json").write_text(json.dumps(old))
    train(_cfg(), "uniform", 60, 0, out)
    meta = json.loads((out / "config.json").read_text())
    assert meta["git_commit"] == "0ld"
    assert [(s["git_commit"], s["steps_from"], s["steps_to"], s["wall_s"] is None)
            for s in meta["segments"]][0] == ("0ld", 0, 40, True)
    assert meta["segments"][1]["steps_from"] == 40 and meta["totals"]["steps"] == 60
