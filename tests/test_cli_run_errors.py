"""``ltlcert train / evaluate / plot`` on bad arguments and broken run directories: one-line
errors naming the flag or the file, exit status 2, no traceback."""

import json
import shutil

import pytest

from ltlcert.cli import main


@pytest.fixture(scope="module")
def run(tiny_run_dir):
    return tiny_run_dir


def _fails(capsys, argv, *expected):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for text in expected:
        assert text in err, err
    return err


@pytest.mark.parametrize("seed", ["-1", "99999999999999999999999"])
def test_train_rejects_seeds_out_of_range(tmp_path, capsys, seed):
    _fails(capsys, ["train", "experiments/example1.toml", "--steps", "10", "--seed", seed,
                    "--out", str(tmp_path / "r"), "--no-progress"], f"got {seed}", "seed")
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("cmd", ["train", "plot"])
def test_out_that_is_a_file_is_refused(tmp_path, capsys, run, cmd):
    f = tmp_path / "file"
    f.write_text("")
    argv = (["train", "experiments/example1.toml", "--steps", "10", "--no-progress"]
            if cmd == "train" else ["plot", str(run)])
    _fails(capsys, argv + ["--out", str(f)], f"{f} is a file, not a directory")


@pytest.mark.parametrize("n", ["0", "-3"])
def test_evaluate_needs_one_initial_state(capsys, run, n):
    _fails(capsys, ["evaluate", str(run), "--initial-states", n],
           f"--initial-states must be ≥ 1, got {n}")


@pytest.mark.parametrize("bins", ["0", "-3"])
def test_plot_needs_one_bin(tmp_path, capsys, run, bins):
    _fails(capsys, ["plot", str(run), "--bins", bins, "--out", str(tmp_path)],
           f"--bins must be ≥ 1, got {bins}")


@pytest.mark.parametrize("curves, expected", [
    (None, "cannot read the training curves"),
    ("", "no column step, member, normalized_reward"),
    ("a,b\n1,2\n", "no column step, member, normalized_reward"),
    ("step,member,normalized_reward\n10,0,x\n", "line 2: expected numbers"),
])
def test_plot_names_a_missing_or_malformed_curves_file(tmp_path, capsys, run, curves,
                                                        expected):
    broken = tmp_path / "run"
    shutil.copytree(run, broken)
    path = broken / "curves.csv"
    path.unlink()
    if curves is not None:
        path.write_text(curves)
    _fails(capsys, ["plot", str(broken), "--out", str(tmp_path / "png")], str(path), expected)


def test_plot_and_evaluate_work_on_the_run(tmp_path, capsys, run):
    assert main(["plot", str(run), "--out", str(tmp_path), "--bins", "1"]) == 0
    assert (tmp_path / "curves.png").read_bytes()[:4] == b"\x89PNG"
    assert main(["evaluate", str(run), "--initial-states", "1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out.splitlines()[-1])["n_initial"] == 1


def test_broken_checkpoint_is_a_clear_error(tmp_path, capsys, run):
    broken = tmp_path / "run"
    shutil.copytree(run, broken)
    (broken / "checkpoint.pt").write_bytes(b"not a checkpoint")
    for cmd in ("evaluate", "plot"):
        _fails(capsys, [cmd, str(broken)], f"{broken / 'checkpoint.pt'}: not a readable")


def test_a_closed_pipe_ends_quietly():
    """``ltlcert reproduce --dry-run | head -1``: no traceback when the reader goes away."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-m", "ltlcert.cli", "reproduce", "--dry-run"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.readline()
    proc.stdout.close()          # the reader is gone before the writer has finished
    err = proc.stderr.read().decode()
    proc.wait(timeout=120)
    assert "Traceback" not in err and "BrokenPipe" not in err, err
