"""ltlcert.outputs: atomic writes, file modes, output directories, provenance."""

import json
import os
import stat
import sys

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ltlcert.errors import ConfigError
from ltlcert.outputs import (atomic_file, atomic_write_json, atomic_write_text, dumps_record,
                             output_dir, run_metadata)


def test_atomic_file_replaces_on_success_and_leaves_nothing_on_failure(tmp_path):
    target = tmp_path / "fig.png"
    target.write_text("old")
    with pytest.raises(RuntimeError):
        with atomic_file(target) as tmp:
            assert tmp.parent == tmp_path and tmp.suffix == ".png"   # savefig reads it
            tmp.write_text("half")
            raise RuntimeError("killed mid-write")
    assert target.read_text() == "old" and sorted(tmp_path.iterdir()) == [target]
    with atomic_file(target) as tmp:
        tmp.write_text("new")
    assert target.read_text() == "new" and sorted(tmp_path.iterdir()) == [target]


def test_written_files_have_the_mode_open_would_give(tmp_path):
    old = os.umask(0o027)
    try:
        atomic_write_text(tmp_path / "a.txt", "x")
        atomic_write_json(tmp_path / "b.json", {"k": [1, 2]}, indent=1)
    finally:
        os.umask(old)
    for name in ("a.txt", "b.json"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o640
    assert (tmp_path / "b.json").read_text() == '{\n "k": [\n  1,\n  2\n ]\n}\n'


_SCALARS = (st.none() | st.booleans() | st.integers() | st.text(max_size=8)
            | st.floats(allow_nan=False, allow_infinity=False))
_JSON = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=4)
                     | st.dictionaries(st.text(max_size=6), inner, max_size=4), max_leaves=20)


@given(_JSON)
def test_dumps_record_reads_back_as_json_dumps_does(data):
    """The record layout is only a layout (for finite numbers; NaN and ±inf are null, tested
    below): json.loads gives what json.dumps would give, in
    the order of sort_keys, and it puts every list of scalars on one line."""
    text = dumps_record(data)
    assert json.dumps(json.loads(text)) == json.dumps(data, sort_keys=True)
    stack = [data]
    while stack:
        x = stack.pop()
        items = list(x.values()) if isinstance(x, dict) else x if isinstance(x, list) else []
        if isinstance(x, list) and not any(isinstance(v, (dict, list)) for v in x):
            assert json.dumps(x) in text, text
        stack += [v for v in items if isinstance(v, (dict, list))]


def test_dumps_record_keeps_per_state_lists_on_one_line():
    text = dumps_record({"eval": {"success": [1, 0, 1], "q": [float("nan")]}, "n": 3})
    assert text == '{\n "eval": {\n  "q": [null],\n  "success": [1, 0, 1]\n },\n "n": 3\n}'


def test_no_json_written_holds_nan_or_infinity(tmp_path):
    """NaN and ±inf are not JSON: every writer of ltlcert.outputs writes them as null."""
    from ltlcert.outputs import atomic_write_json, finite_json

    data = {"a": float("nan"), "b": [float("inf"), -float("inf"), 1.5], "c": {"d": 2}}
    assert finite_json(data) == {"a": None, "b": [None, None, 1.5], "c": {"d": 2}}
    atomic_write_json(tmp_path / "x.json", data)
    for text in ((tmp_path / "x.json").read_text(), dumps_record(data)):
        assert json.loads(text, parse_constant=lambda c: pytest.fail(c)) == finite_json(data)


def test_output_dir_names_the_file_in_the_way(tmp_path):
    (tmp_path / "f").write_text("")
    assert output_dir(tmp_path / "new/deep", "--out").is_dir()
    with pytest.raises(ConfigError, match=r"--out .*/f/sub: .*/f is a file, not a directory"):
        output_dir(tmp_path / "f/sub", "--out")
    assert not output_dir(tmp_path / "later", "--work", create=False).exists()


def test_run_metadata_without_importing_torch():
    meta = run_metadata()
    assert set(meta) == {"versions", "git_commit", "git_dirty", "platform", "cpu"}
    assert isinstance(meta["cpu"], str) and meta["cpu"]
    assert {"python", "ltlcert", "numpy", "torch"} <= set(meta["versions"])
    assert meta["git_dirty"] in (True, False, None)
    if meta["git_commit"] is not None:
        assert len(meta["git_commit"]) == 40 and isinstance(meta["git_dirty"], bool)


def test_importing_outputs_loads_neither_torch_nor_matplotlib():
    import subprocess

    code = ("import sys, ltlcert.outputs as o; o.run_metadata(); "
            "print('torch' in sys.modules, 'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.split() == ["False", "False"]
