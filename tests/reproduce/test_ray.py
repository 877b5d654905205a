"""The Ray backend runs the same jobs on a local Ray instance (``ltlcert[ray]``)."""

import os

import pytest

from ltlcert.reproduce.jobs import Job
from ltlcert.reproduce.runner import load_result, run_jobs

ray = pytest.importorskip("ray", reason="the optional extra ltlcert[ray] is not installed")


def test_two_jobs_on_a_local_ray_instance(tmp_path):
    jobs = [Job("a", "noop", {"x": 1}), Job("b", "noop", {"x": 2}, ("a",)),
            Job("c", "no-such-kind", {})]
    rep = run_jobs(jobs, tmp_path, backend="ray", n_jobs=2)
    assert sorted(rep.ran) == ["a", "b"] and list(rep.failed) == ["c"]
    assert "KeyError" in rep.failed["c"]
    a, b = load_result(tmp_path, "a"), load_result(tmp_path, "b")
    assert (a["echo"], b["echo"]) == ({"x": 1}, {"x": 2})
    assert os.getpid() not in (a["pid"], b["pid"])   # ran in Ray workers
    assert not ray.is_initialized()                   # the backend shut its instance down
    assert run_jobs(jobs[:2], tmp_path, backend="ray", n_jobs=2).skipped == ["a", "b"]


def test_ray_that_cannot_start_is_one_line(tmp_path, capsys, monkeypatch):
    """Issue 29, item 15: under a memory cap ray.init raised and printed a 31-line traceback
    (exit 1); an environment failure is one line and exit 2."""
    from ltlcert.cli import main

    def fails(**kwargs):
        raise RuntimeError("Failed to start the GCS server.\n  many more lines of Ray's own")

    monkeypatch.setattr(ray, "init", fails)
    monkeypatch.setattr(ray, "is_initialized", lambda: False)
    code = main(["reproduce", "--quick", "--configs", "example1", "--backend", "ray", "--jobs",
                 "2", "--out", str(tmp_path / "out"), "--work", str(tmp_path / "work")])
    err = capsys.readouterr().err
    # status lines and warnings (the QUICK RUN notice) may come first: the error is one line
    lines = [line for line in err.splitlines()
             if not line.startswith(("[reproduce]", "warning:"))]
    assert code == 2 and lines == ["ltlcert reproduce: error: --backend ray: Ray could not "
                                   "start (a local instance): RuntimeError: Failed to start "
                                   "the GCS server."], err
