"""Issue 29, items 1, 2 (the DRN side) and 4 (caps before parsing): every reader refuses bad
input with one ``LtlcertError`` naming the file and line, and never reads a number, a file or
a nesting depth it was not built for. Each case below raised a Python exception (or was read
wrongly) before the fix."""

from __future__ import annotations

import pytest

from ltlcert.automata.hoa import from_hoa, read_hoa
from ltlcert.cli import main
from ltlcert.config import load_config, parse_override
from ltlcert.errors import ConfigError, DRNError, HOAError
from ltlcert.inputs import MAX_DEPTH, nesting_depth, read_json, read_text
from ltlcert.mdp.drn import read_drn

HEAD = ("@type: MDP\n@parameters\n\n@reward_models\nr\n@nr_states\n1\n@nr_choices\n1\n"
        "@model\n")
ONE = HEAD + "state 0 init\n\taction 0 [1]\n\t\t0 : 1\n"
HOA = ('HOA: v1\nStates: 1\nStart: 0\nAP: 1 "a"\nAcceptance: 1 Inf(0)\n--BODY--\n'
       'State: 0\n[0] 0 {0}\n[!0] 0\n--END--\n')


def _cli(capsys, argv):
    code = main(argv)
    err = capsys.readouterr().err
    return code, err


@pytest.mark.parametrize("text, match", [
    (ONE.replace("\t\t0 : 1", "\t\t" + "1" * 5000 + " : 1"), r"line 13: successor 1{27}\.\.\."),
    (ONE.replace("@nr_states\n1", "@nr_states\n" + "9" * 5000), r"@nr_states 9{27}\.\.\."),
    (ONE.replace("state 0 init", "state " + "0" * 4999 + "1 init"), "line 11: state"),
    (ONE.replace("0 : 1", "0 : 1" + "0" * 400 + "/1"), "line 13: number .* 403 characters"),
    (ONE.replace("0 : 1", "0 : 1e400"), "line 13: the number '1e400' is not finite"),
    (ONE.replace("[1]", "[inf]"), "line 12: the number 'inf' is not finite"),
    (ONE.replace("action 0", "action " + "7" * 5000), r"line 12: action label 7{27}"),
])
def test_drn_huge_numbers_are_refused_with_the_line(text, match):
    # ValueError "Exceeds the limit (4300 digits)" or OverflowError before the fix
    with pytest.raises(DRNError, match=match):
        read_drn(text)


def test_drn_quoted_label_with_a_space_is_one_label():
    mdp = read_drn(ONE.replace("state 0 init", 'state 0 init "x y" z'))
    assert sorted(mdp.labels) == ["x y", "z"]        # was "x" and "y": split in two
    with pytest.raises(DRNError, match='line 11: malformed labels'):
        read_drn(ONE.replace("state 0 init", 'state 0 init "x y'))


@pytest.mark.parametrize("method", ["vi", "pi", "lp"])
def test_drn_rewards_near_overflow_are_refused_by_every_method(tmp_path, capsys, method):
    # pi: IndexError, lp: cvxpy ValueError, vi: 1M iterations before the fix
    path = tmp_path / "big.drn"
    path.write_text(ONE.replace("[1]", "[1e308]"))
    code, err = _cli(capsys, ["mdp", "discounted", str(path), "--reward", "r", "--gamma",
                              "0.9", "--method", method])
    assert code == 2 and "near float overflow" in err and len(err.splitlines()) == 1


def test_hoa_huge_and_unicode_integers_are_refused_with_the_line():
    with pytest.raises(HOAError, match=r"line 8: integer 9{12}\.\.\. has 5000 digits"):
        from_hoa(HOA.replace("State: 0\n[0] 0", "State: 0\n[0] " + "9" * 5000))
    with pytest.raises(HOAError, match="line 2: unexpected character '²'"):
        from_hoa(HOA.replace("States: 1", "States: ²"))     # int("²") raised ValueError


def test_hoa_file_reader_caps_the_size_and_names_the_file(tmp_path, monkeypatch):
    import ltlcert.automata.hoa as hoa

    path = tmp_path / "a.hoa"
    path.write_text(HOA)
    assert read_hoa(path).n_states >= 1
    monkeypatch.setattr(hoa, "MAX_HOA_BYTES", 100)
    with pytest.raises(HOAError, match=r"a\.hoa: the file has \d+ bytes, more than"):
        read_hoa(path)
    with pytest.raises(HOAError, match=r"at most 100 are read"):
        from_hoa(HOA)


def test_file_size_is_checked_before_reading(tmp_path):
    path = tmp_path / "big.txt"
    with open(path, "wb") as fh:          # sparse: 1 GiB that is never read
        fh.truncate(1 << 30)
    with pytest.raises(ConfigError, match=r"big\.txt: the file has 1073741824 bytes"):
        read_text(path, 1 << 20)
    with pytest.raises(DRNError, match=r"big\.txt: the file has 1073741824 bytes"):
        read_drn(path)


def test_nesting_is_bounded_before_parsing(tmp_path):
    assert nesting_depth('{"a": [1, "[[[", {"b": []}]} # [[[') == 4
    deep = tmp_path / "deep.json"
    deep.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(ConfigError, match=f"deep.json: nested 100000 deep; at most {MAX_DEPTH}"):
        read_json(deep)
    cfg = tmp_path / "deep.toml"
    cfg.write_text("x = " + "[" * 100_000 + "]" * 100_000 + "\n")   # RecursionError before
    with pytest.raises(ConfigError, match="deep.toml: nested 100000 deep"):
        load_config(cfg)
    assert parse_override("x=" + "[" * 5000)[1] == "[" * 5000    # not TOML: kept as text


def test_json_reader_names_the_file_and_byte(tmp_path):
    p = tmp_path / "x.json"
    p.write_text('{"rate": NaN, "n": [1, 2')        # NaN: as Python's json writes it
    with pytest.raises(ConfigError, match="x.json: not valid JSON .Expecting"):
        read_json(p)
    p.write_bytes(b'{"a": "\xff"}')
    with pytest.raises(ConfigError, match="x.json: not a UTF-8 text file .byte 7"):
        read_json(p)
