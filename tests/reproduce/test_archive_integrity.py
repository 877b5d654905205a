"""Issue 29, items 8, 9 and 10: an archive proves its own integrity (SHA256SUMS, verified by
``demo`` and by every ``reproduce`` before it reads the archive), its records are checked
before use, and nothing outside it is ever loaded. Each case failed before: a traceback, a
policy loaded from outside the archive (exit 0), or an edited record that changed a table."""

from __future__ import annotations

import json
import os
import shutil
from pathlib import Path

import pytest

from ltlcert.cli import main
from ltlcert.errors import ArchiveMismatchError
from ltlcert.reproduce.manifest import MANIFEST_NAME, read_manifest, verify_archive, write_manifest

RESULTS = Path(__file__).resolve().parents[2] / "experiments" / "results"
ARCHIVES = sorted(p for p in RESULTS.rglob("archive") if p.is_dir())
RECORD = "jobs/evaluate/example1/uniform/s0/result.json"


@pytest.fixture
def archive(tmp_path):
    copy = tmp_path / "archive"
    shutil.copytree(RESULTS / "archive", copy)
    return copy


def _demo(archive: Path, tmp_path: Path, capsys) -> tuple[int, str]:
    code = main(["-q", "demo", "--archive", str(archive), "--out", str(tmp_path / "demo"),
                 "--jobs", "1"])
    return code, capsys.readouterr().err


def _report_only(archive: Path, tmp_path: Path, capsys) -> tuple[int, str]:
    code = main(["reproduce", "--configs", "example1", "--seeds", "1", "--report-only",
                 "--no-figures", "--archive", str(archive), "--out", str(tmp_path / "out"),
                 "--work", str(tmp_path / "work")])
    return code, capsys.readouterr().err


@pytest.mark.parametrize("archive_dir", ARCHIVES, ids=lambda p: str(p.relative_to(RESULTS)))
def test_every_committed_archive_matches_its_committed_manifest(archive_dir):
    assert verify_archive(archive_dir) == len(read_manifest(archive_dir)) > 0


def test_an_edited_record_is_refused_by_demo_and_report_only_naming_the_file(
        archive, tmp_path, capsys):
    path = archive / RECORD
    rec = json.loads(path.read_text())
    rec["eval"]["success"][4] = 1                  # ex. 1 ours 89.4% -> 90.6%, exit 0 before
    path.write_text(json.dumps(rec))
    for run in (_demo, _report_only):
        code, err = run(archive, tmp_path, capsys)
        assert code == 2 and f"{RECORD} does not match its SHA-256 in {MANIFEST_NAME}" in err
        assert len(err.splitlines()) == 1
    assert not (tmp_path / "work" / "jobs").exists()     # nothing was laid into the work dir


def test_an_edited_cpu_is_refused(archive, tmp_path, capsys):
    (train,) = archive.glob("jobs/train/example1/uniform/s0/result.json")
    train.write_text(train.read_text().replace('"cpu": "', '"cpu": "Another CPU, not '))
    code, err = _demo(archive, tmp_path, capsys)
    assert code == 2 and "jobs/train/example1/uniform/s0/result.json does not match" in err


def test_unlisted_missing_and_symlinked_files_are_refused(archive, tmp_path, capsys):
    outside = tmp_path / "outside"
    outside.mkdir()
    (outside / "secret").write_text("x")
    (archive / "runs" / "evil").symlink_to(outside)      # copied into --work before
    code, err = _report_only(archive, tmp_path, capsys)
    assert code == 2 and "runs/evil is a symlink" in err
    assert not (tmp_path / "work" / "runs" / "evil").exists()
    (archive / "runs" / "evil").unlink()
    (archive / "jobs" / "extra.json").write_text("{}")
    assert _demo(archive, tmp_path, capsys) == (2, f"ltlcert demo: error: {archive}: "
                                                   f"jobs/extra.json is not in {MANIFEST_NAME} "
                                                   f"(1 such file(s)); it is not evidence of "
                                                   f"this archive\n")
    (archive / "jobs" / "extra.json").unlink()
    (archive / RECORD).unlink()
    code, err = _demo(archive, tmp_path, capsys)
    assert code == 2 and f"{RECORD} is listed in {MANIFEST_NAME} but missing" in err


@pytest.mark.parametrize("line", ["../outside/x", "/etc/passwd", "jobs//x", "./jobs/x"])
def test_manifest_paths_that_leave_the_archive_are_refused(archive, line):
    with open(archive / MANIFEST_NAME, "a") as fh:
        fh.write(f"{'0' * 64}  {line}\n")
    with pytest.raises(ArchiveMismatchError, match="is not a path inside the archive"):
        verify_archive(archive)


@pytest.mark.parametrize("run", ["../../outside/RUN", "/" + "tmp/outside/RUN", "..", 5, None])
def test_a_record_naming_a_run_outside_the_archive_is_refused(archive, tmp_path, capsys, run):
    path = archive / RECORD
    rec = json.loads(path.read_text())
    rec["run"] = run
    path.write_text(json.dumps(rec))
    write_manifest(archive)         # even an archive whose manifest was regenerated
    code, err = _demo(archive, tmp_path, capsys)
    assert code == 2 and f"{RECORD}: 'run' must name a directory of the archive's runs/" in err


@pytest.mark.parametrize("edit, message", [
    (lambda text: text[:-20], "not valid JSON"),
    (lambda text: b"\xff" + text, "not a UTF-8 text file"),
    (lambda text: b"7", "a record is a JSON object, got int"),
    (lambda text: b'"a run"', "a record is a JSON object, got str"),
    (lambda text: _set(text, "member", 5), "a record names member 5, the run has 1"),
    (lambda text: _set(text, "member", "x"), "'member' must be a nonnegative integer"),
    (lambda text: _set(text, "member", True), "'member' must be a nonnegative integer"),
    (lambda text: _drop(text, "sets"), "'sets' must map set names"),
    (lambda text: _set(text, "sets", {"eval": [10 ** 9, 0]}), "sets.eval must be [states"),
    (lambda text: _set(text, "sets", {"eval": [30, 0], "tight": [5, 1]}),
     "'tight' must hold 5 integers"),
])
def test_broken_records_are_one_line_naming_the_file(archive, tmp_path, capsys, edit, message):
    path = archive / RECORD
    path.write_bytes(edit(path.read_bytes()))
    write_manifest(archive)
    code, err = _demo(archive, tmp_path, capsys)
    assert code == 2 and message in err and len(err.splitlines()) == 1, err
    assert "Traceback" not in err


def _set(text: bytes, key: str, value) -> bytes:
    rec = json.loads(text)
    rec[key] = value
    return json.dumps(rec).encode()


def _drop(text: bytes, key: str) -> bytes:
    rec = json.loads(text)
    del rec[key]
    return json.dumps(rec).encode()


def test_manifest_command_writes_and_checks(archive, capsys):
    os.unlink(archive / MANIFEST_NAME)
    with pytest.raises(ArchiveMismatchError, match="no SHA256SUMS"):
        verify_archive(archive)
    assert main(["manifest", str(archive)]) == 0
    assert main(["manifest", "--check", str(archive)]) == 0
    assert (archive / MANIFEST_NAME).read_bytes() == (RESULTS / "archive" / MANIFEST_NAME
                                                      ).read_bytes()
    assert "files match SHA256SUMS" in capsys.readouterr().out


@pytest.mark.parametrize("target, content, message", [
    ("jobs/evaluate/example1/uniform/s0/done.json", b"[1, 2]", "a record is a JSON object"),
    ("jobs/evaluate/example1/uniform/s0/done.json", b'{"key": 5}', "'key' must be a string"),
    ("jobs/train/example1/uniform/s0/result.json", None, "'cpu' has the wrong type"),
    # an evaluation without its "run" skipped every check (KeyError in the report; found by
    # the 10-minute fuzz run of the archive surface)
    ("jobs/evaluate/example1/uniform/s0/result.json", "drop-run", "'run' must"),
])
def test_report_only_checks_every_imported_record(archive, tmp_path, capsys, target, content,
                                                  message):
    path = archive / target
    if content is None:
        rec = json.loads(path.read_text())
        rec["cpu"] = 5
        content = json.dumps(rec).encode()
    elif content == "drop-run":
        rec = json.loads(path.read_text())
        del rec["run"], rec["episode_steps"]
        content = json.dumps(rec).encode()
    path.write_bytes(content)
    write_manifest(archive)
    code, err = _report_only(archive, tmp_path, capsys)       # a traceback before
    assert code == 2 and target in err and message in err and len(err.splitlines()) == 1, err


@pytest.mark.parametrize("experiment", [None, "9" * 40, {"name": "example1"}])
def test_demo_refuses_a_run_config_that_is_not_a_config(archive, tmp_path, capsys, experiment):
    # found by the 10-minute archive fuzz rerun: KeyError / TypeError in demo's figures
    run = next((archive / "runs").iterdir())
    meta = json.loads((run / "config.json").read_text())
    meta["experiment"] = experiment
    (run / "config.json").write_text(json.dumps(meta))
    write_manifest(archive)
    from ltlcert.fuzz import _echo_simulation

    undo = _echo_simulation()
    try:
        code = main(["-q", "demo", "--archive", str(archive), "--out", str(tmp_path / "demo"),
                     "--jobs", "1"])
    finally:
        undo()
    err = capsys.readouterr().err
    assert code == 2 and "config.json" in err and len(err.strip().splitlines()) == 1, err


def test_demo_reads_a_run_config_through_the_config_reader(archive):
    # found by the 10-minute archive fuzz rerun: a config.json without evaluation.starts (a
    # valid config: the key has a default) was a KeyError in demo's figures
    from ltlcert.commands.demo import _config_data

    run = next((archive / "runs").iterdir())
    meta = json.loads((run / "config.json").read_text())
    del meta["experiment"]["evaluation"]["starts"]
    (run / "config.json").write_text(json.dumps(meta))
    assert "starts" in _config_data(archive, run.name)["evaluation"]
