"""Issue 29, item 7: policy.npz is checked member by member from the .npy headers before any
data is decompressed; every damaged or foreign file is one ConfigError (exit 2)."""

from __future__ import annotations

import io
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest

import ltlcert.rl.policy as policy
from ltlcert.cli import main
from ltlcert.errors import ConfigError
from ltlcert.rl.policy import POLICY_FILE, read_policy_arrays
from ltlcert.rl.train import load_agent

RUNS = Path(__file__).resolve().parents[1] / "experiments/results/archive/runs"


@pytest.fixture
def run(tmp_path):
    src = sorted(RUNS.iterdir())[0]
    dst = tmp_path / src.name
    shutil.copytree(src, dst)
    return dst


def _arrays(run: Path) -> dict[str, np.ndarray]:
    with np.load(run / POLICY_FILE) as z:
        return {k: z[k] for k in z.files}


def _refused(run: Path, capsys, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_agent(run)
    assert main(["evaluate", str(run), "--initial-states", "2", "--horizon", "3"]) == 2
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "Traceback" not in err


def test_the_committed_policy_reads_as_before(run):
    assert {k: v.tolist() for k, v in read_policy_arrays(run / POLICY_FILE).items()} == \
        {k: v.tolist() for k, v in _arrays(run).items()}


def test_a_bare_npy_named_policy_npz(run, capsys):
    np.save(run / "x.npy", np.zeros((1, 2, 3), np.float32))
    (run / "x.npy").replace(run / POLICY_FILE)           # TypeError before the fix
    _refused(run, capsys, "not a readable policy file")


def test_a_bit_flipped_policy(run, capsys):
    data = bytearray((run / POLICY_FILE).read_bytes())
    data[len(data) // 3] ^= 0x10                         # zlib.error before the fix
    (run / POLICY_FILE).write_bytes(bytes(data))
    _refused(run, capsys, "policy.npz")


@pytest.mark.parametrize("dtype", [np.complex64, np.bool_, np.int32, np.float64])
def test_weights_that_are_not_float32_are_refused_not_cast(run, capsys, dtype):
    arrays = _arrays(run)
    arrays["actor_w0"] = arrays["actor_w0"].astype(dtype)   # accepted (cast) before the fix
    np.savez_compressed(run / POLICY_FILE, **arrays)
    _refused(run, capsys, "member 'actor_w0.npy': .* a layer is float32")


def test_non_finite_weights_are_refused(run, capsys):
    arrays = _arrays(run)
    arrays["critic_b0"][0, 0, 0] = np.nan
    np.savez_compressed(run / POLICY_FILE, **arrays)
    _refused(run, capsys, "critic_b0.npy': weights that are not finite")


def test_a_huge_member_is_refused_from_its_header(run, capsys):
    """A header that claims 1.6 GB (the data is never read: before the fix a 1.5 GiB member
    was decompressed in full, 3.27 GB RSS, before the shape check)."""
    head = io.BytesIO()
    np.lib.format.write_array_header_1_0(head, {"descr": "<f4", "fortran_order": False,
                                                "shape": (1, 20_000, 20_000)})
    with zipfile.ZipFile(run / POLICY_FILE, "a") as zf:
        zf.writestr("actor_w9.npy", head.getvalue() + b"\0" * 64)
    _refused(run, capsys, r"actor_w9.npy': shape \(1, 20000, 20000\) is too large")


def test_the_decompressed_size_is_capped_before_reading(run, capsys, monkeypatch):
    monkeypatch.setattr(policy, "MAX_POLICY_BYTES", 1000)
    _refused(run, capsys, "bytes decompressed, more than")


def test_foreign_members_and_pickles_are_refused(run, capsys):
    with zipfile.ZipFile(run / POLICY_FILE, "a") as zf:
        zf.writestr("evil.pkl", b"cos\nsystem\n(S'true'\ntR.")
    _refused(run, capsys, "member 'evil.pkl': not an array of a policy")


@pytest.mark.parametrize("path, value, match", [
    # found by the 10-minute fuzz run of the npz surface (its config.json branch)
    (("n_seeds",), -1, r"n_seeds must be an integer in \[0, 2\*\*63\), got -1"),
    (("n_seeds",), float("inf"), r"n_seeds must be an integer"),     # OverflowError
    (("n_seeds",), 10 ** 9, r"the config says \[64, 64\] and 1000000000"),   # 39 TB alloc
    (("seed",), 10 ** 40, r"seed must be an integer"),
    (("ddpg", "hidden"), [32, 64], r"actor has hidden sizes \[64, 64\]"),
    (("ddpg", "epsilon_explore"), 10 ** 400, r"ddpg.epsilon_explore must be a finite number"),
])
def test_a_config_json_that_does_not_fit_the_arrays_is_refused_before_allocating(
        run, capsys, path, value, match):
    import json

    meta = json.loads((run / "config.json").read_text())
    node = meta
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    (run / "config.json").write_text(json.dumps(meta))
    _refused(run, capsys, match)


def test_a_header_numpy_cannot_tokenize_is_refused(run, capsys):
    # found by the 10-minute npz fuzz rerun: numpy's header parser raised tokenize.TokenError
    arrays = _arrays(run)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        for name, a in arrays.items():
            data = io.BytesIO()
            np.save(data, a)
            raw = data.getvalue()
            if name == "actor_w0":           # an unclosed brace in the header dict
                raw = raw.replace(b"'descr'", b"{'descr'", 1)
            zf.writestr(f"{name}.npy", raw)
    (run / POLICY_FILE).write_bytes(buf.getvalue())
    _refused(run, capsys, "not a readable policy file")


def test_an_unknown_compression_method_is_refused(run, capsys):
    # found by the 10-minute npz fuzz rerun: zipfile's NotImplementedError escaped
    data = bytearray((run / POLICY_FILE).read_bytes())
    central = data.index(b"PK\x01\x02")          # the first member's central directory entry
    data[central + 10:central + 12] = (99).to_bytes(2, "little")     # its compression method
    (run / POLICY_FILE).write_bytes(bytes(data))
    _refused(run, capsys, "not a readable policy file")
