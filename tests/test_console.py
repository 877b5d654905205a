"""What a command says on the way (issue 28 item 8): status lines through logging, progress
bars through tqdm, both on stderr; ``-q``/``--quiet``, ``-v``/``--verbose`` and
``--progress`` before or after the command; errors stay one line with exit status 2."""

import io
import json
import logging

import pytest

from ltlcert import console
from ltlcert.cli import main


@pytest.fixture(scope="module")
def run(tiny_run_dir):
    return str(tiny_run_dir)


def _evaluate(capsys, run, before=(), after=()):
    assert main([*before, "evaluate", run, "--no-write", "--json", *after]) == 0
    return capsys.readouterr()


def test_status_lines_go_to_stderr_and_quiet_silences_them(run, capsys):
    capsys.readouterr()
    plain = _evaluate(capsys, run)
    quiet = _evaluate(capsys, run, ["--quiet"])
    after = _evaluate(capsys, run, after=["-q"])         # the option after the command
    assert json.loads(plain.out) == json.loads(quiet.out) == json.loads(after.out)
    assert plain.err.startswith("simulating 1 seed(s)") and "debug:" not in plain.err
    assert quiet.err == after.err == ""


def test_verbose_adds_debug_lines(run, capsys):
    capsys.readouterr()
    for err in (_evaluate(capsys, run, ["--verbose"]).err,
                _evaluate(capsys, run, after=["-v"]).err):
        assert "debug: cli: ltlcert " in err and "simulating 1 seed(s)" in err


def test_no_bar_without_a_terminal_and_one_with_progress_on(run, capsys):
    err = _evaluate(capsys, run, ["--progress", "auto"]).err     # capsys: not a terminal
    assert "\r" not in err and "evaluate:" not in err
    forced = _evaluate(capsys, run, after=["--progress", "on"])
    assert "evaluate: 100%" in forced.err and "step" in forced.err
    assert json.loads(forced.out)["schema"] == "ltlcert.evaluation/1"   # stdout stays clean


def test_bars_follow_the_terminal_and_quiet(monkeypatch):
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    monkeypatch.setattr("sys.stderr", Terminal())
    try:
        console.configure("normal", "auto")
        assert console.bars_enabled()
        console.configure("quiet", "auto")
        assert not console.bars_enabled()
        console.configure("quiet", "on")         # asked for: drawn even when quiet
        assert console.bars_enabled()
        console.configure("verbose", "off")
        assert not console.bars_enabled()
        with console.bar(3, desc="x") as b:      # a disabled bar takes updates silently
            b.update(3)
        assert console.bar(3, desc="x", enabled=True).disable is False
    finally:
        console.configure()
    with pytest.raises(ValueError, match="progress must be one of auto, on, off"):
        console.configure("normal", "sometimes")


def test_errors_stay_one_line_and_verbose_shows_the_traceback_first(tmp_path, capsys):
    for options in ([], ["-q"]):
        assert main([*options, "evaluate", str(tmp_path / "nope")]) == 2
        err = capsys.readouterr().err
        assert len(err.splitlines()) == 1 and err.startswith("ltlcert evaluate: error: ")
    assert main(["evaluate", str(tmp_path / "nope"), "-v"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines[-1].startswith("ltlcert evaluate: error: ") and "nope" in lines[-1]
    assert "Traceback (most recent call last):" in lines


def test_quiet_and_verbose_exclude_each_other(capsys):
    with pytest.raises(SystemExit) as e:
        main(["-q", "translate", "F a", "--verbose"])
    assert e.value.code == 2 and "give --quiet or --verbose, not both" in capsys.readouterr().err


def test_log_lines_are_formatted_by_level(capsys):
    console.configure("verbose")
    try:
        log = console.get_logger("ltlcert.reproduce.runner")
        log.debug("d")
        log.info("i")
        log.warning("w")
        log.error("e")
    finally:
        console.configure()
    assert capsys.readouterr().err.splitlines() == [
        "debug: reproduce.runner: d", "i", "warning: w", "error: e"]
    assert logging.getLogger("ltlcert").level == logging.INFO


def test_certify_and_reproduce_keep_progress_off_stdout(run, tmp_path, capsys):
    assert main(["certify", run, "--engine", "abstraction", "--grid", "4x4x4", "--hold", "5",
                 "--budget", "0", "--horizon", "10", "--n-tight", "4", "--out-dir",
                 str(tmp_path)]) == 0
    cap = capsys.readouterr()
    assert cap.out.startswith("certified: ") and "round " not in cap.out
    assert "round 0:" in cap.err      # no bar here: a line per round
    assert main(["reproduce", "--quick", "--configs", "example2", "--dry-run", "--work",
                 str(tmp_path / "w")]) == 0
    assert capsys.readouterr().err == ""      # a dry run only lists: nothing on stderr
