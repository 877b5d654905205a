"""Text and JSON listings: the tables read back from them equal the automaton's."""

import json
import re

import numpy as np
import pytest

from ltlcert.automata import annotate, exclusive_letters, translate
from ltlcert.automata.guards import cubes_letters
from ltlcert.automata.text import edge_groups, to_json, to_text
from ltlcert.ltl import holds, parse

CASES = [("F(a & F b)", [["a", "b"]]), ("GF a & GF b", []), ("FG a | GF b", []),
         ("G(a -> F b) & F c", [["a", "c"]]), ("F G !a U b", []), ("false", [])]
EDGE = re.compile(r"^  \[(?P<guard>.*)\] → (?P<target>\d+)(?: \{(?P<acc>[\d,]+)\})?"
                  r"(?: b\{(?P<b>[\d,]+)\})?$")


def _guard_letters(guard, aps):
    f = parse(guard)
    return np.array([holds(f, [], [{p for i, p in enumerate(aps) if s >> i & 1}])
                     for s in range(1 << len(aps))])


def _tables_from_text(text, aut):
    n, L, m = aut.n_states, aut.n_letters, aut.n_acc
    nxt = np.full((n, L), -1)
    acc = np.zeros((m, n, L), bool)
    b = np.zeros((m, n, L), bool)
    eps, e_sets, q = [[] for _ in range(n)], {}, None
    for line in text.splitlines()[1:]:
        if line.startswith("State "):
            q = int(line.split()[1])
            continue
        if line.startswith("  E(V="):
            v, guard = line[len("  E(V="):].split("): ")
            e_sets[q, v] = _guard_letters(guard, aut.aps)
            continue
        match = EDGE.match(line)
        if match is None:
            continue
        target = int(match["target"])
        if match["guard"] == "ε":
            eps[q].append(target)
            continue
        letters = _guard_letters(match["guard"], aut.aps)
        assert (nxt[q, letters] == -1).all(), "two edges on one letter"
        nxt[q, letters] = target
        for name, table in (("acc", acc), ("b", b)):
            for i in (match[name] or "").split(","):
                if i:
                    table[int(i), q, letters] = True
    return nxt, acc, b, eps, e_sets


@pytest.mark.parametrize("formula, groups", CASES)
def test_text_listing_gives_back_the_tables(formula, groups):
    aut = translate(formula)
    text = to_text(aut)
    nxt, acc, b, eps, _ = _tables_from_text(text, aut)
    assert np.array_equal(nxt, aut.next) and np.array_equal(acc, aut.acc)
    assert not b.any()
    assert tuple(tuple(e) for e in eps) == aut.eps
    for q in range(aut.n_states):
        part = "D" if aut.in_deterministic_part[q] else "N"
        assert f"State {q} " in text and f"[{part}" in text.split(f"State {q} ")[1]


@pytest.mark.parametrize("formula, groups", CASES)
def test_text_listing_with_annotation(formula, groups):
    aut = translate(formula)
    ann = annotate(aut, exclusive_letters(aut.aps, groups))
    text = to_text(aut, ann)
    nxt, acc, b, eps, e_sets = _tables_from_text(text, aut)
    assert np.array_equal(nxt, aut.next) and np.array_equal(acc, aut.acc)
    assert np.array_equal(b, ann.b)
    m = aut.n_acc
    for q in range(aut.n_states):
        header = next(line for line in text.splitlines() if line.startswith(f"State {q} "))
        assert ("trap" in header.split("[")[-1].split(", ")) == bool(ann.trap[q])
        for v in range(1, ann.full + 1):
            bits = "".join(str(v >> i & 1) for i in range(m))
            want = ann.e_letters()[v, q]
            got = e_sets.get((q, bits), np.zeros(aut.n_letters, bool))
            # E's guard may use unrealizable letters as don't-cares.
            assert np.array_equal(got & ann.letters, want)


@pytest.mark.parametrize("formula, groups", CASES)
def test_json_is_serialisable_and_faithful(formula, groups):
    aut = translate(formula)
    for ann in (None, annotate(aut, exclusive_letters(aut.aps, groups))):
        data = json.loads(json.dumps(to_json(aut, ann)))
        assert data["aps"] == list(aut.aps) and data["initial"] == aut.initial
        assert len(data["states"]) == aut.n_states
        for q, state in enumerate(data["states"]):
            assert state["part"] == ("D" if aut.in_deterministic_part[q] else "N")
            assert [e["target"] for e in state["eps"]] == list(aut.eps[q])
            seen = np.zeros(aut.n_letters, int)
            for e in state["edges"]:
                letters = np.zeros(aut.n_letters, bool)
                letters[e["letters"]] = True
                seen += letters
                assert (aut.next[q, letters] == e["target"]).all()
                assert np.array_equal(cubes_letters([tuple(c) for c in e["cubes"]],
                                                    len(aut.aps)), letters)
                assert np.array_equal(_guard_letters(e["guard"], aut.aps), letters)
                for i in range(aut.n_acc):
                    assert (aut.acc[i, q, letters] == (i in e["acc"])).all()
                    if ann is not None:
                        assert (ann.b[i, q, letters] == (i in e["b"])).all()
            assert (seen == 1).all()
            if ann is not None:
                assert state["trap"] == bool(ann.trap[q])
                assert state["sweep"] == [int(x) for x in ann.sweep[:, q]]
                assert len(state["e_sets"]) == ann.full


def test_edge_groups_cover_each_letter_once():
    aut = translate("FG a | GF b")
    for q, edges in enumerate(edge_groups(aut)):
        letters = sum(e.letters.astype(int) for e in edges if not e.eps)
        assert (letters == 1).all()
        assert sorted(e.target for e in edges if e.eps) == sorted(aut.eps[q])


def test_listing_with_many_acceptance_sets():
    from ltlcert.automata import LDBA, check_ldba

    # Packing (target, marks, b) into one int64 used to overflow for m ≥ 32.
    m, nxt = 62, np.array([[1, 2], [2, 0], [0, 1]])
    acc = np.fromfunction(lambda i, q, s: (i + q + s) % 3 == 0, (m, 3, 2), dtype=int)
    aut = LDBA(("a",), 0, nxt, acc, ((),) * 3, np.ones(3, bool))
    check_ldba(aut)
    got_nxt, got_acc, _, _, _ = _tables_from_text(to_text(aut), aut)
    assert np.array_equal(got_nxt, nxt) and np.array_equal(got_acc, acc)
