"""DRN files: round trips, Storm reads what we write, we read what Storm writes, errors."""

import numpy as np
import pytest
import stormpy
from hypothesis import given, settings, strategies as st

from ltlcert.errors import DRNError, LtlcertError
from ltlcert.mdp import FiniteMDP, random_mdp, read_drn, write_drn
from ltlcert.mdp.drn import drn_text
from ltlcert.mdp.storm import storm_check, to_stormpy


def same(m1, m2, atol=0.0):
    assert m1.n_states == m2.n_states and m1.n_choices == m2.n_choices
    assert np.array_equal(m1.row_groups, m2.row_groups)
    assert abs(m1.transitions - m2.transitions).max() <= atol
    assert np.array_equal(m1.initial, m2.initial)
    # DRN lists labels per state, so a label that holds nowhere cannot be written.
    assert sorted(k for k, v in m1.labels.items() if v.any()) == sorted(m2.labels)
    for k in m2.labels:
        assert np.array_equal(m1.labels[k], m2.labels[k])
    assert sorted(m1.rewards) == sorted(m2.rewards)
    for k in m1.rewards:
        np.testing.assert_allclose(m1.rewards[k], m2.rewards[k], rtol=0, atol=max(atol, 0))


@settings(max_examples=25)
@given(st.integers(1, 40), st.integers(0, 10**6))
def test_round_trip_is_exact(n, seed):
    m = random_mdp(n, choices=(1, 4), aps=("a", "b", "goal"), rewards=("r", "cost"), seed=seed)
    same(m, read_drn(drn_text(m)))


def test_storm_reads_our_file(tmp_path):
    m = random_mdp(60, aps=("a", "b"), rewards=("r", "s"), seed=7)
    write_drn(m, tmp_path / "m.drn")
    sm = stormpy.build_model_from_drn(str(tmp_path / "m.drn"))
    assert (sm.nr_states, sm.nr_choices, sm.nr_transitions) == (60, m.n_choices, m.n_transitions)
    assert list(sm.initial_states) == [0]
    for label in ("a", "b"):
        assert sorted(sm.labeling.get_states(label)) == np.flatnonzero(m.labels[label]).tolist()
    # Same numbers: the values of a discounted property agree with the model built in memory.
    for r in ("r", "s"):
        prop = f'R{{"{r}"}}max=? [ Cdiscount=0.9 ]'
        np.testing.assert_allclose(storm_check(sm, prop), storm_check(m, prop), rtol=1e-12)


def test_we_read_storms_export(tmp_path):
    m = random_mdp(50, aps=("a", "b"), rewards=("r",), seed=8)
    stormpy.io.export_to_drn(to_stormpy(m), str(tmp_path / "s.drn"))
    text = (tmp_path / "s.drn").read_text()
    assert "@value_type: double" in text
    # Storm marks exactly the initial state 0 with "init" (after the state's rewards).
    states = [line.split() for line in text.splitlines() if line.startswith("state ")]
    assert len(states) == 50 and [s[1] for s in states if "init" in s[2:]] == ["0"]
    # Storm prints ~10 significant digits: equal up to that rounding.
    same(m, read_drn(tmp_path / "s.drn"), atol=1e-9)


def test_storm_reads_init_as_the_initial_states(tmp_path):
    # Why a label "init" cannot be written: Storm's initial states are its "init" states.
    (tmp_path / "m.drn").write_text(HEAD + GOOD.replace("state 1", "state 1 init"))
    sm = stormpy.build_model_from_drn(str(tmp_path / "m.drn"))
    assert list(sm.initial_states) == [0, 1] == sorted(sm.labeling.get_states("init"))


def test_a_label_named_init_is_rejected_not_lost(tmp_path):
    m = random_mdp(6, aps=("a",), seed=1)
    init = np.zeros(6, dtype=bool)
    init[[2, 3]] = True
    m = FiniteMDP(m.transitions, m.row_groups, {**m.labels, "init": init}, m.rewards)
    with pytest.raises(DRNError, match=r"<drn>: cannot write the label 'init'.*rename") as info:
        drn_text(m)
    assert isinstance(info.value, LtlcertError)
    with pytest.raises(DRNError, match=r"m\.drn: cannot write the label 'init'"):
        write_drn(m, tmp_path / "m.drn")
    assert not list(tmp_path.iterdir())        # nothing half-written
    # A label "init" that holds nowhere is dropped like every empty label.
    empty = FiniteMDP(m.transitions, m.row_groups, {**m.labels, "init": np.zeros(6, bool)})
    same(empty, read_drn(drn_text(empty)))


def test_state_rewards_are_added_to_each_choice():
    text = """@type: MDP
@parameters

@reward_models
r
@nr_states
2
@nr_choices
3
@model
state 0 [10] init
	action a [1]
		1 : 1
	action b
		0 : 0.25
		1 : 3/4
state 1 [0.5] goal
	action 0 [2]
		1 : 1
"""
    m = read_drn(text)
    assert m.rewards["r"].tolist() == [11.0, 10.0, 2.5]
    assert m.actions.tolist() == [0, 1, 0] and m.labels["goal"].tolist() == [False, True]
    assert m.transitions[1].toarray().tolist() == [[0.25, 0.75]]


def test_dtmc_is_read_as_mdp():
    text = "@type: DTMC\n@parameters\n\n@reward_models\n\n@nr_states\n2\n@model\n" \
           "state 0 init\n\taction 0\n\t\t1 : 1\nstate 1\n\taction 0\n\t\t1 : 1\n"
    m = read_drn(text)
    assert m.n_choices == 2 and m.initial.tolist() == [0]


HEAD = "@type: MDP\n@parameters\n\n@reward_models\n\n@nr_states\n2\n@nr_choices\n2\n@model\n"
GOOD = "state 0 init\n\taction 0\n\t\t1 : 1\nstate 1\n\taction 0\n\t\t1 : 1\n"


@pytest.mark.parametrize("text, match", [
    (HEAD + GOOD.replace("1 : 1\nstate 1", "1 : 0.5\nstate 1"),
     r"<drn>, line 12: the probabilities of this action sum to 0.5, not 1"),
    (HEAD + GOOD.replace("\t\t1 : 1\nstate 1", "\t\t1 : x\nstate 1"),
     r"line 13: expected a number, got 'x'"),
    (HEAD + GOOD.replace("\t\t1 : 1\nstate 1", "\t\t7 : 1\nstate 1"),
     r"line 13: successor 7 out of range 0..1"),
    # Integers that do not fit an int64 are refused with their line, not an OverflowError.
    (HEAD + GOOD.replace("\t\t1 : 1\nstate 1", f"\t\t{2**63} : 1\nstate 1"),
     rf"line 13: successor {2**63} out of range 0..1"),
    (HEAD + GOOD.replace("\t\t1 : 1\nstate 1", f"\t\t{10**40} : 1\nstate 1"),
     r"line 13: successor 10{26}\.\.\. out of range 0..1"),
    (HEAD + GOOD.replace("action 0\n\t\t1", f"action {2**63}\n\t\t1", 1),
     rf"line 12: action label {2**63} out of range 0..{2**63 - 1}"),
    (HEAD + GOOD.replace("\t\t1 : 1\nstate 1", "\t\t\u00b2 : 1\nstate 1"),
     r"line 13: expected 'successor : probability'"),
    (HEAD.replace("@nr_states\n2", "@nr_states\n\u00b2") + GOOD,
     r"@nr_states must be a nonnegative integer"),
    (HEAD + GOOD.replace("state 1", "state 2"), r"line 14: states must be listed in order"),
    (HEAD + "\taction 0\n" + GOOD, r"line 11: an action before the first state"),
    (HEAD + GOOD + "bogus\n", r"line 17: expected 'state', 'action'"),
    (HEAD.replace("MDP", "CTMC") + GOOD, r"line 10: unsupported model type 'CTMC'"),
    (HEAD.replace("@parameters\n", "@parameters\np q\n") + GOOD, "line 3: parametric"),
    (HEAD.replace("@nr_choices\n2", "@nr_choices\n3") + GOOD, "@nr_choices says 3"),
    (HEAD.replace("@nr_states\n2", "@nr_states\n3") + GOOD, "@nr_states says 3"),
    (HEAD.replace("@model\n", "") + GOOD.replace("state 0", "@foo\nstate 0"),
     r"line 10: unknown section @foo"),
    (HEAD.replace("\n\n@nr", "\nr\n@nr") + GOOD.replace("state 0", "state 0 [1, 2]"),
     r"line 11: 2 reward values for 1 reward models \(r\)"),
    ("@type: MDP\n@nr_states\n1\n", "missing @model"),
    (HEAD + "state 0 [1\n", r"line 11: unclosed '\['"),
    (HEAD + "state 0\n\taction 0\n\t\t0 : 1\nstate 1\n", "state 1 has no action"),
])
def test_malformed_files_name_the_line(text, match):
    with pytest.raises(DRNError, match=match) as info:
        read_drn(text)
    assert isinstance(info.value, LtlcertError)


def test_an_action_label_below_2_63_is_kept():
    text = HEAD + GOOD.replace("action 0\n\t\t1", f"action {2**63 - 1}\n\t\t1", 1)
    assert read_drn(text).actions.tolist() == [2**63 - 1, 0]


def test_the_cli_reports_an_overflowing_index_in_one_line(tmp_path, capsys):
    from ltlcert.cli import main

    (tmp_path / "m.drn").write_text(HEAD + GOOD.replace("\t\t1 : 1\nstate 1",
                                                        f"\t\t{2**64} : 1\nstate 1"))
    assert main(["mdp", "pmax", str(tmp_path / "m.drn"), "--ltl", "F goal"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "m.drn, line 13: successor" in err and "Traceback" not in err


PRISM = """mdp
module m
  s : [0..3] init 0;
  [a] s=0 -> 0.5:(s'=1) + 0.5:(s'=2);
  [b] s=0 -> 1:(s'=3);
  [] s>0 -> 1:(s'=s);
endmodule
label "goal" = s=2 | s=3;
rewards
  s=0 : 1;
  [a] true : 2;
endrewards
rewards "cost"
  [b] true : 3;
  s=1 : 0.25;
endrewards
"""


@pytest.mark.parametrize("named", [True, False])
def test_storms_export_with_an_unnamed_reward_structure_round_trips(tmp_path, named):
    # PRISM's `rewards ... endrewards` has the empty name; Storm writes the names line as
    # "cost  " (each name and a space), or " " when the unnamed structure is the only one.
    prism = PRISM if named else PRISM.split('rewards "cost"')[0]
    (tmp_path / "m.prism").write_text(prism)
    sm = stormpy.build_model(stormpy.parse_prism_program(str(tmp_path / "m.prism")))
    assert sorted(sm.reward_models) == (["", "cost"] if named else [""])
    stormpy.io.export_to_drn(sm, str(tmp_path / "s.drn"))
    names_line = (tmp_path / "s.drn").read_text().split("@reward_models\n")[1].split("\n")[0]
    assert names_line == ("cost  " if named else " ")
    m = read_drn(tmp_path / "s.drn")
    assert sorted(m.rewards) == sorted(sm.reward_models)
    # Storm's vectors, state rewards folded into every choice (as Storm does).
    state_of = np.repeat(np.arange(sm.nr_states), np.diff(m.row_groups))
    for name, rm in sm.reward_models.items():
        want = np.zeros(sm.nr_choices)
        if rm.has_state_rewards:
            want += np.array(rm.state_rewards)[state_of]
        if rm.has_state_action_rewards:
            want += np.array(rm.state_action_rewards)
        np.testing.assert_allclose(m.rewards[name], want, rtol=0, atol=0)
    np.testing.assert_allclose(m.rewards[""], [1 + 2, 1 + 0, 0, 0, 0])
    # ... and its answers ("R" alone names the unnamed model when it is the only one).
    props = ['R{"cost"}max=? [ F "goal" ]'] if named else ['Rmax=? [ F "goal" ]']
    for prop in props:
        np.testing.assert_allclose(storm_check(m, prop), storm_check(sm, prop), rtol=1e-12)
    # Back out through our writer: Storm reads it and we read it, unchanged.
    write_drn(m, tmp_path / "m.drn")
    sm2 = stormpy.build_model_from_drn(str(tmp_path / "m.drn"))
    assert sorted(sm2.reward_models) == sorted(sm.reward_models)
    for prop in props:
        np.testing.assert_allclose(storm_check(sm2, prop), storm_check(sm, prop), rtol=1e-12)
    same(m, read_drn(tmp_path / "m.drn"))


def test_missing_file_names_it(tmp_path):
    with pytest.raises(DRNError, match="nope.drn: cannot read"):
        read_drn(tmp_path / "nope.drn")


def test_non_utf8_file_names_it(tmp_path):
    (tmp_path / "bom.drn").write_bytes(b"\xff\xfe" + (HEAD + GOOD).encode())
    with pytest.raises(DRNError, match=r"bom\.drn: not a UTF-8 text file"):
        read_drn(tmp_path / "bom.drn")


def test_no_init_state_is_refused_not_guessed(tmp_path):
    (tmp_path / "m.drn").write_text(HEAD + GOOD.replace("state 0 init", "state 0"))
    sm = stormpy.build_model_from_drn(str(tmp_path / "m.drn"))
    with pytest.raises(RuntimeError, match="label init is invalid"):   # no initial state
        sm.initial_states
    with pytest.raises(DRNError, match=r"m\.drn, line 16: no state is labelled 'init'"):
        read_drn(tmp_path / "m.drn")


@pytest.mark.parametrize("labels, rewards, bad", [
    ({"my goal": [1]}, {}, "label 'my goal'"),
    ({'a"b': [1]}, {}, "label 'a\"b'"),
    ({"[x]": [1]}, {}, r"label '\[x\]'"),
    ({"": [1]}, {}, "label ''"),
    ({}, {"my cost": None}, "reward model 'my cost'"),
])
def test_names_that_would_not_read_back_are_refused(tmp_path, labels, rewards, bad):
    m = random_mdp(3, seed=2)
    lab = {k: np.isin(np.arange(3), v) for k, v in labels.items()}
    rew = {k: np.ones(m.n_choices) for k in rewards}
    m = FiniteMDP(m.transitions, m.row_groups, lab, rew)
    with pytest.raises(DRNError, match=f"m.drn: cannot write the {bad}"):
        write_drn(m, tmp_path / "m.drn")
    assert not list(tmp_path.iterdir())


def test_write_refuses_a_directory_or_missing_parent(tmp_path):
    m = random_mdp(3, seed=3)
    (tmp_path / "d").mkdir()
    with pytest.raises(DRNError, match=r"d: is a directory"):
        write_drn(m, tmp_path / "d")
    with pytest.raises(DRNError, match=r"x\.drn: the directory '.*nodir' does not exist"):
        write_drn(m, tmp_path / "nodir" / "x.drn")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["d"]    # no stray temp file


def test_write_is_atomic_with_a_unique_temp_and_open_mode(tmp_path, monkeypatch):
    import os

    m = random_mdp(4, aps=("a",), seed=4)
    (tmp_path / "m.drn.tmp").write_text("someone else's")      # the old fixed temp name
    seen = []
    real = os.replace
    monkeypatch.setattr(os, "replace", lambda a, b: (seen.append(a), real(a, b)))
    write_drn(m, tmp_path / "m.drn")
    assert seen[0] != str(tmp_path / "m.drn.tmp") and not os.path.exists(seen[0])
    assert (tmp_path / "m.drn.tmp").read_text() == "someone else's"
    umask = os.umask(0)
    os.umask(umask)
    assert (tmp_path / "m.drn").stat().st_mode & 0o777 == 0o666 & ~umask
    same(m, read_drn(tmp_path / "m.drn"))


@pytest.mark.parametrize("blank, storm_reads_it", [("", True), ("\t", False), ("  ", False)])
def test_blank_lines_inside_the_model_are_read_as_storm_reads_them(tmp_path, blank,
                                                                    storm_reads_it):
    # Storm skips an empty line but takes a line of only whitespace for a transition and
    # refuses the file: ltlcert accepts exactly what Storm accepts (found by the fuzzer's
    # Storm oracle).
    path = tmp_path / "m.drn"
    path.write_text(HEAD + GOOD.replace("\t\t1 : 1\nstate 1", f"\t\t1 : 1\n{blank}\nstate 1"))
    try:
        stormpy.build_model_from_drn(str(path))
        storm_ok = True
    except RuntimeError:
        storm_ok = False
    assert storm_ok == storm_reads_it
    if storm_reads_it:
        assert read_drn(path).n_states == 2
    else:
        with pytest.raises(DRNError, match=r"line 14: a line of only whitespace"):
            read_drn(path)


@pytest.mark.parametrize("text, match", [
    (HEAD.replace("@nr_states\n2\n", "@nr_states\n2\n@nr_states\n2\n"),
     r"line 8: @nr_states given twice"),
    (HEAD.replace("@parameters", " @parameters"), r"line 2: whitespace around '@parameters'"),
])
def test_header_lines_storm_refuses_are_refused(tmp_path, text, match):
    # Found by the fuzzer's Storm oracle: both files were read by ltlcert, refused by Storm.
    path = tmp_path / "m.drn"
    path.write_text(text + GOOD)
    with pytest.raises(RuntimeError, match="WrongFormat"):
        stormpy.build_model_from_drn(str(path))
    with pytest.raises(DRNError, match=match):
        read_drn(path)


def test_a_label_listed_twice_on_a_state_holds_once():
    m = read_drn(HEAD + GOOD.replace("state 0 init", "state 0 init a init a"))
    assert m.initial.tolist() == [0] and m.labels["a"].tolist() == [True, False]


@pytest.mark.parametrize("text, match", [
    (HEAD.replace("@type: MDP", "@type:  MDP") + GOOD, r"line 1: expected '@type: <value>'"),
    (HEAD.replace("@nr_states\n2", "@nr_states\n2 ") + GOOD, r"line 7: whitespace around '2'"),
    (HEAD + GOOD.replace("\t\t1 : 1\nstate 1", "\t\t1: 1\nstate 1"), r"line 13: expected 'suc"),
    (HEAD + GOOD.replace("\t\t1 : 1\nstate 1", "\t\t1    : 1\nstate 1"), r"line 13: expected"),
    (HEAD + GOOD.replace("state 1\n", "state  1\n"), r"line 14: expected 'state <index>"),
])
def test_spacing_that_storm_refuses_is_refused(tmp_path, text, match):
    # Found by the fuzzer's Storm oracle: Storm reads these fields at fixed offsets.
    path = tmp_path / "m.drn"
    path.write_text(text)
    with pytest.raises(RuntimeError, match="WrongFormat|InvalidType"):
        stormpy.build_model_from_drn(str(path))
    with pytest.raises(DRNError, match=match):
        read_drn(path)


def test_a_character_storm_would_drop_after_the_colon_is_refused(tmp_path):
    # Storm drops the character after ':' — '0 :1.5e-1' would be .5e-1 there, 0.15 here.
    text = HEAD + GOOD.replace("\t\t1 : 1\nstate 1", "\t\t0 :1.5e-1\n\t\t1 : 0.85\nstate 1")
    with pytest.raises(DRNError, match=r"line 13: expected 'successor : probability'"):
        read_drn(text)


@pytest.mark.parametrize("prob", ["0.5\u0663", "0.5_0", "\u0660.5"])
def test_numbers_are_ascii_as_storm_reads_them(tmp_path, prob):
    # Python's float() reads Unicode digits and underscores; Storm does not (found by the
    # fuzzer's Storm oracle): such a number is refused, not read as another value.
    text = HEAD + GOOD.replace("\t\t1 : 1\nstate 1", f"\t\t0 : {prob}\n\t\t1 : 0.5\nstate 1")
    path = tmp_path / "m.drn"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(RuntimeError, match="WrongFormat"):
        stormpy.build_model_from_drn(str(path))
    with pytest.raises(DRNError, match=r"line 13: expected a number"):
        read_drn(path)
