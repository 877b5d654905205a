"""HOA output and input: exact round trip, languages preserved, the spec's examples, errors."""

import itertools
import random

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from ltlcert.automata import LDBA, check_ldba
from ltlcert.automata.hoa import from_hoa, to_hoa
from ltlcert.automata.lasso import accepts
from ltlcert.automata.translate import translate
from ltlcert.errors import AutomatonError, HOAError
from ltlcert.ltl import holds, parse
from ltlcert.testing import formulas, lassos


def _same_ldba(a: LDBA, b: LDBA) -> bool:
    return (a.aps == b.aps and a.initial == b.initial and np.array_equal(a.next, b.next)
            and np.array_equal(a.acc, b.acc) and a.eps == b.eps
            and np.array_equal(a.in_deterministic_part, b.in_deterministic_part)
            and a.state_names == b.state_names)


def _strip_ltlcert_headers(text: str) -> str:
    return "\n".join(line for line in text.splitlines() if not line.startswith("ltlcert-"))


def _all_lassos(aps, max_prefix=2, max_loop=2):
    if len(aps) >= 3:  # 8 letters: keep the enumeration small
        max_prefix, max_loop = min(max_prefix, 1), min(max_loop, 2)
    letters = [frozenset(c) for r in range(len(aps) + 1) for c in itertools.combinations(aps, r)]
    for lp in range(max_prefix + 1):
        for ll in range(1, max_loop + 1):
            for word in itertools.product(letters, repeat=lp + ll):
                yield word[:lp], word[lp:]


FORMULAS = ["F(a & F b)", "GF a & GF b", "FG a", "FG a | GF b", "a U b", "G(a -> F b)",
            "X(a R b) | FG !a", "(a W b) M c", "G F a -> G F b", "false", "true"]


@pytest.mark.parametrize("text", FORMULAS)
@pytest.mark.parametrize("keep_epsilon", [False, True])
def test_round_trip_is_exact(text, keep_epsilon):
    aut = translate(text)
    hoa = to_hoa(aut, keep_epsilon=keep_epsilon, name=text)
    back = from_hoa(hoa)
    assert _same_ldba(back, aut)
    assert to_hoa(back, keep_epsilon=keep_epsilon, name=text) == hoa


@pytest.mark.parametrize("text", FORMULAS)
@pytest.mark.parametrize("keep_epsilon", [False, True])
def test_general_reader_preserves_language(text, keep_epsilon):
    """Without the ltlcert headers the file is read as any tool's HOA: same language."""
    f = parse(text)
    aut = translate(f)
    other = from_hoa(_strip_ltlcert_headers(to_hoa(aut, keep_epsilon=keep_epsilon)))
    check_ldba(other)
    aps = sorted(f.aps) or ["a"]
    for prefix, loop in _all_lassos(aps):
        assert accepts(other, prefix, loop) == holds(f, prefix, loop), (prefix, loop)


@settings(max_examples=40)
@given(formulas(("a", "b"), max_depth=4), st.lists(lassos(("a", "b")), min_size=5, max_size=5))
def test_random_formulas_round_trip_and_language(f, words):
    aut = translate(f)
    for keep in (False, True):
        hoa = to_hoa(aut, keep_epsilon=keep)
        assert to_hoa(from_hoa(hoa), keep_epsilon=keep) == hoa
        other = from_hoa(_strip_ltlcert_headers(hoa))
        for prefix, loop in words:
            assert accepts(other, prefix, loop) == holds(f, prefix, loop)


def test_output_format_details():
    aut = translate("FG a")
    hoa = to_hoa(aut, keep_epsilon=True)
    assert 'AP: 2 "a" "epsilon"' in hoa
    assert "[1] " in hoa  # an ε-edge, labelled by the epsilon proposition alone
    body = hoa.split("--BODY--")[1]
    for line in body.splitlines():
        if line.startswith("[") and not line.startswith("[1]"):
            assert "!1" in line
    plain = to_hoa(aut)
    assert "epsilon" not in plain.split("--BODY--")[0].split("AP:")[1].split("\n")[0]
    assert plain.startswith("HOA: v1\n") and plain.endswith("--END--\n")
    assert "acc-name: Buchi\nAcceptance: 1 Inf(0)\n" in plain
    gen = to_hoa(translate("GF a & GF b"))
    assert "acc-name: generalized-Buchi 2\nAcceptance: 2 Inf(0)&Inf(1)\n" in gen
    assert "properties: trans-labels explicit-labels trans-acc complete deterministic" in gen


def test_reserved_epsilon_name():
    aut = translate("F epsilon")
    with pytest.raises(AutomatonError, match="reserved"):
        to_hoa(aut)


# ---- the HOA specification's examples (https://adl.github.io/hoaf/) ------------------------

SPEC_AUT3_IMPLICIT = """HOA: v1
name: "GFa & GFb"
States: 1
Start: 0
acc-name: generalized-Buchi 2
Acceptance: 2 (Inf(0) & Inf(1))
AP: 2 "a" "b"
--BODY--
State: 0
  0       /* !a  & !b */
  0 {0}   /*  a  & !b */
  0 {1}   /* !a  &  b */
  0 {0 1} /*  a  &  b */
--END--
"""

SPEC_AUT3_EXPLICIT = """HOA: v1
name: "GFa & GFb"
States: 1
Start: 0
acc-name: generalized-Buchi 2
Acceptance: 2 (Inf(0) & Inf(1))
AP: 2 "a" "b"
--BODY--
State: 0
[!0 & !1] 0
[0 & !1]  0 {0}
[!0 & 1]  0 {1}
[0 & 1]   0 {0 1}
--END--
"""

SPEC_AUT4_ALIASES = """HOA: v1
name: "GFa & GF(b & c)"
States: 1
Start: 0
acc-name: generalized-Buchi 2
Acceptance: 2 (Inf(0) & Inf(1))
AP: 3 "a" "b" "c"
Alias: @a 0
Alias: @bc 1 & 2
--BODY--
State: 0
[!@a & !@bc] 0
[@a & !@bc]  0 {0}
[!@a & @bc]  0 {1}
[@a & @bc]   0 {0 1}
--END--
"""

SPEC_AUT6 = """HOA: v1
States: 3
Start: 0
acc-name: Buchi
Acceptance: 1 Inf(0)
AP: 1 "a"
--BODY--
State: 0
 [0] 1
 [!0]  2
State: 1  /* former state 0 */
 [0] 1 {0}
 [!0] 2 {0}
State: 2  /* former state 1 */
 [0] 1
 [!0] 2
--END--
"""

SPEC_AUT7 = """HOA: v1
name: "GFa | G(b <-> Xa)"
Start: 0
acc-name: Buchi
Acceptance: 1 Inf(0)
AP: 2 "a" "b"
properties: explicit-labels trans-labels
--BODY--
State: 0
 [t] 1
 [1] 2
 [!1] 3
State: 1 "GFa"
 [0] 1 {0}
 [!0] 1
State: 2 "a & G(b <-> Xa)" {0}
 [0&1] 2
 [0&!1] 3
State: 3 "!a & G(b <-> Xa)" {0}
 [!0&1] 2
 [!0&!1] 3
--END--
"""

SPEC_AUT8 = SPEC_AUT7.replace('"a & G(b <-> Xa)" {0}', '"a & G(b <-> Xa)"').replace(
    '"!a & G(b <-> Xa)" {0}', '"!a & G(b <-> Xa)"').replace("[0&1] 2\n", "[0&1] 2 {0}\n"
    ).replace("[0&!1] 3\n", "[0&!1] 3 {0}\n").replace("[!0&1] 2\n", "[!0&1] 2 {0}\n"
    ).replace("[!0&!1] 3\n", "[!0&!1] 3 {0}\n")

SPEC_AUT2_RABIN = """HOA: v1
States: 3
Start: 0
acc-name: Rabin 1
Acceptance: 2 (Fin(0) & Inf(1))
AP: 2 "a" "b"
--BODY--
State: 0 "a U b" { 0 }
  2  /* !a  & !b */
  0  /*  a  & !b */
  1  /* !a  &  b */
  1  /*  a  &  b */
State: 1 { 1 }
  1 1 1 1       /* four transitions on one line */
State: 2 "sink state" { 0 }
  2 2 2 2
--END--
"""

SPEC_AUT11_ALTERNATING = """HOA: v1
name: "(Fa & G(b&Xc)) | c"
States: 4
Start: 0&2
Start: 3
acc-name: co-Buchi
Acceptance: 1 Fin(0)
AP: 3 "a" "b" "c"
--BODY--
State: 0 "Fa"
[t] 0 {0}
[0] 1
State: 1 "true"
[t] 1
State: 2 "G(b&Xc)"
[1] 2&3
State: 3 "c"
[2] 1
--END--
"""

SPEC_AUT5_WRING = """HOA: v1
name: "GFa"
States: 2
Start: 0
Start: 1
acc-name: Buchi
Acceptance: 1 Inf(0)
AP: 1 "a"
--BODY--
State: [0] 0 {0}
  0 1
State: [!0] 1
  0 1
--END--
"""


@pytest.mark.parametrize("text, formula", [
    (SPEC_AUT3_IMPLICIT, "GF a & GF b"),
    (SPEC_AUT3_EXPLICIT, "GF a & GF b"),
    (SPEC_AUT4_ALIASES, "GF a & GF(b & c)"),
    (SPEC_AUT6, "GF a"),
    (SPEC_AUT7, "GF a | G(b <-> X a)"),
    (SPEC_AUT8, "GF a | G(b <-> X a)"),
    (SPEC_AUT5_WRING, "GF a"),  # nondeterministic everywhere: semi-determinised
])
def test_spec_examples_have_their_language(text, formula):
    aut = from_hoa(text)
    check_ldba(aut)
    f = parse(formula)
    for prefix, loop in _all_lassos(sorted(f.aps), 2, 2):
        assert accepts(aut, prefix, loop) == holds(f, prefix, loop), (prefix, loop)
    # What we write reads back exactly.
    assert to_hoa(from_hoa(to_hoa(aut))) == to_hoa(aut)


def test_deterministic_input_stays_deterministic():
    aut = from_hoa(SPEC_AUT6)
    assert aut.is_deterministic and aut.in_deterministic_part.all() and aut.n_states == 3
    aut7 = from_hoa(SPEC_AUT7)
    assert aut7.has_epsilon and not aut7.in_deterministic_part[aut7.initial]


@pytest.mark.parametrize("text, line, message", [
    (SPEC_AUT2_RABIN, 5, "unsupported acceptance"),
    (SPEC_AUT11_ALTERNATING, 4, "alternating"),
])
def test_spec_examples_outside_the_supported_class(text, line, message):
    with pytest.raises(HOAError, match=message) as info:
        from_hoa(text, source="spec.hoa")
    assert info.value.line == line
    assert str(info.value).startswith(f"spec.hoa, line {line}: ")


# ---- random semi-deterministic automata, written by hand, checked by an independent NBA ----

def _random_sdba(rng: random.Random, general: bool = False):
    """Edges (src, letters, dst, marks) of a random semi-deterministic TGBA, and its starts.

    With ``general`` the "N" part may also carry marks: an arbitrary TGBA.
    """
    k, m = rng.choice([1, 2]), rng.choice([1, 2])
    n_n, n_d = rng.randint(general, 3), rng.randint(1, 3)
    det = [False] * n_n + [True] * n_d
    n = n_n + n_d
    letters = range(1 << k)
    edges = []
    for q in range(n_n, n):  # deterministic part: at most one edge per letter, maybe missing
        for s in letters:
            if rng.random() < 0.85:
                edges.append((q, {s}, rng.randrange(n_n, n), rng.randrange(1 << m)))
    for q in range(n_n):  # nondeterministic part: a few random edges
        for _ in range(rng.randint(0, 4)):
            target = rng.randrange(n)
            marks = rng.randrange(1 << m) if det[target] else rng.randrange(1, 1 << m) \
                if general else 0
            edges.append((q, {s for s in letters if rng.random() < 0.5}, target, marks))
    starts = rng.sample(range(n), min(n, rng.choice([1, 1, 2])))
    return k, m, n, [e for e in edges if e[1]], starts


def _write_hoa(k, m, n, edges, starts, rng: random.Random) -> str:
    aps = ["a", "b"][:k]
    lines = ["HOA: v1", "/* written by the test */"]
    if rng.random() < 0.5:
        lines.append(f"States: {n}")
    lines += [f"Start: {s}" for s in starts]
    lines.append(f"AP: {k} " + " ".join(f'"{p}"' for p in aps))
    lines.append("Acceptance: %d %s" % (m, "&".join(f"Inf({i})" for i in range(m))))
    lines.append("--BODY--")
    for q in range(n):
        lines.append(f"State: {q}")
        for src, letters, dst, marks in edges:
            if src != q:
                continue
            terms = [" & ".join(("" if s >> i & 1 else "!") + str(i) for i in range(k))
                     for s in sorted(letters)]
            acc = " {" + " ".join(str(i) for i in range(m) if marks >> i & 1) + "}"
            lines.append(f"[{' | '.join(terms)}] {dst}{acc if marks else ''}")
    lines.append("--END--")
    return "\n".join(lines)


def _nba_accepts(k, m, n, edges, starts, prefix, loop):
    """Independent witness: SCCs of the (state, position) product of the raw edge list."""
    word = [sum(1 << i for i, p in enumerate("ab"[:k]) if p in x) for x in (*prefix, *loop)]
    L, p = len(word), len(prefix)
    g = nx.DiGraph()
    marks_on = {}
    for i, s in enumerate(word):
        j = i + 1 if i + 1 < L else p
        for src, letters, dst, marks in edges:
            if s in letters:
                g.add_edge((src, i), (dst, j))
                marks_on[(src, i), (dst, j)] = marks_on.get(((src, i), (dst, j)), 0) | marks
    reach = set()
    for q in starts:
        if (q, 0) in g:
            reach |= nx.descendants(g, (q, 0)) | {(q, 0)}
    for comp in nx.strongly_connected_components(g):
        if not comp & reach:
            continue
        seen = 0
        for u in comp:
            for v in g.successors(u):
                if v in comp:
                    seen |= marks_on[u, v]
        if seen == (1 << m) - 1:
            return True
    return False


@pytest.mark.parametrize("seed", range(50))
def test_random_semi_deterministic_automata(seed):
    rng = random.Random(seed)
    k, m, n, edges, starts = _random_sdba(rng)
    aut = from_hoa(_write_hoa(k, m, n, edges, starts, rng))
    check_ldba(aut)
    words = list(_all_lassos(["a", "b"][:k], 2, 2))
    for prefix, loop in rng.sample(words, min(len(words), 40)):
        assert accepts(aut, prefix, loop) == _nba_accepts(k, m, n, edges, starts, prefix, loop)


@pytest.mark.parametrize("seed", range(40))
def test_random_general_automata_are_semi_determinised(seed):
    rng = random.Random(1000 + seed)
    k, m, n, edges, starts = _random_sdba(rng, general=True)
    aut = from_hoa(_write_hoa(k, m, n, edges, starts, rng))
    check_ldba(aut)
    words = list(_all_lassos(["a", "b"][:k], 2, 2))
    for prefix, loop in rng.sample(words, min(len(words), 40)):
        assert accepts(aut, prefix, loop) == _nba_accepts(k, m, n, edges, starts, prefix, loop)


# ---- other input features --------------------------------------------------------------------

def test_epsilon_conventions():
    # The epsilon proposition (any position) and Owl's unlabelled ε-edges mean the same.
    with_ap = """HOA: v1
States: 3 Start: 0 AP: 2 "epsilon" "a" Acceptance: 1 Inf(0)
--BODY--
State: 0 [!0] 0 [0] 1
State: 1 [!0&1] 1 {0} [!0&!1] 2
State: 2 [!0] 2
--END--"""
    owl = """HOA: v1
States: 3 Start: 0 AP: 1 "a" Acceptance: 1 Inf(0)
--BODY--
State: 0 [t] 0 1
State: 1 [0] 1 {0} [!0] 2
State: 2 [t] 2
--END--"""
    f = parse("FG a")
    for text in (with_ap, owl):
        aut = from_hoa(text)
        assert aut.aps == ("a",) and aut.has_epsilon
        for prefix, loop in _all_lassos(["a"], 3, 2):
            assert accepts(aut, prefix, loop) == holds(f, prefix, loop)


def test_state_labels_quoted_names_and_incomplete_automata():
    text = r"""HOA: v1 States: 2 Start: 0 AP: 2 "x \"1\"" "b" acc-name: Buchi Acceptance: 1 Inf(0)
--BODY--
State: [0] 0 "first /* not a comment */" {0}
  0
State: [!0 & 1] 1
  0
--END--"""
    aut = from_hoa(text)
    assert aut.aps == ('x "1"', "b")
    assert aut.state_names[aut.initial] == "first /* not a comment */"
    check_ldba(aut)
    x = 'x "1"'
    assert accepts(aut, [], [{x}])
    assert not accepts(aut, [], [{"b"}])  # state 0 needs x: rejected by the sink
    assert aut.n_states == 2  # state 1 is unreachable; the sink was added


def test_acceptance_t_and_f():
    base = 'HOA: v1 States: 1 Start: 0 AP: 1 "a" Acceptance: %s --BODY-- State: 0 [0] 0 --END--'
    all_acc = from_hoa(base % "0 t")
    assert accepts(all_acc, [], [{"a"}]) and not accepts(all_acc, [], [set()])
    none = from_hoa(base % "1 f")
    assert not accepts(none, [], [{"a"}])
    unused = from_hoa(base.replace("[0] 0", "[0] 0 {1}") % "3 Inf(1)")
    assert unused.n_acc == 1 and accepts(unused, [], [{"a"}])


def test_empty_and_startless_automata():
    aut = from_hoa('HOA: v1 States: 0 AP: 0 Acceptance: 1 Inf(0) --BODY-- --END--')
    assert not accepts(aut, [], [set()])
    check_ldba(aut)


BAD = [
    ("", 1, "starts with 'HOA: v1'"),
    ("HOA: v2\n", 1, "unsupported HOA version"),
    ("HOA: v1\nStates: 1\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[0] 0\n--END--", 6,
     "out of range"),
    ("HOA: v1\nStates: 1\n--BODY--\n--END--", None, "Acceptance: header is missing"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\nAP: 2 \"a\"\n--BODY--\n--END--", 3, "declares 2"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\nAP: 2 \"a\" \"a\"\n--BODY--\n--END--", 3, "different"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\nStates: 1\nStates: 1\n--BODY--\n--END--", 4, "twice"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\nAlphabet: 3\n--BODY--\n--END--", 3, "uppercase"),
    ("HOA: v1\nAcceptance: 1 Fin(0)\n--BODY--\n--END--", 2, "unsupported acceptance"),
    ("HOA: v1\nAcceptance: 2 Inf(0) | Inf(1)\n--BODY--\n--END--", 2, "unsupported"),
    ("HOA: v1\nAcceptance: 1 Inf(3)\n--BODY--\n--END--", 2, "unsupported"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[0] 0\n--END--", 5,
     "proposition 0 is out of range"),
    ("HOA: v1\nAP: 1 \"a\"\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[0 & ] 0\n--END--", 6,
     "unexpected 'end' in a label"),
    ("HOA: v1\nAP: 1 \"a\"\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[0 & (0] 0\n--END--",
     6, r"unclosed '\('"),
    ("HOA: v1\nAP: 1 \"a\"\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[@x] 0\n--END--", 6,
     "alias @x is not defined"),
    ("HOA: v1\nAP: 1 \"a\"\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[0 0\n--END--", 7,
     "unclosed label"),
    ("HOA: v1\nAP: 1 \"a\"\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n0\n--END--", 5,
     "implicit labels need exactly 2"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\nState: 0\n--END--", 5,
     "defined twice"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n--END--\nHOA: v1", 6, "after --END--"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n", 5, "--END--"),
    ("HOA: v1\n/* open\n comment\nAcceptance: 1 Inf(0)", 2, "unterminated comment"),
    ("HOA: v1\nname: \"open\nAcceptance: 1 Inf(0)", 2, "unterminated string"),
    ("HOA: v1\nAcceptance: 1 Inf(0) --ABORT--\n", 2, "aborted"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0 $\n--END--", 4, "unexpected character"),
    ("HOA: v1\nStates: 01\nAcceptance: 1 Inf(0)\n--BODY--\n--END--", 2, "leading zero"),
    ("HOA: v1\nAP: 2 \"a\" \"epsilon\"\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[1&0] 0\n"
     "--END--", 6, "depends on other propositions"),
    ("HOA: v1\nStart: 0\nAP: 2 \"a\" \"epsilon\"\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n"
     "[1] 1\nState: 1\n[!1] 1 {0}\n[!1] 2\nState: 2\n[!1] 2\n--END--", 6,
     "not limit-deterministic.*must be limit-deterministic already"),
    ("HOA: v1\nStart: 0\nAP: 1 \"a\"\nAcceptance: 1 Inf(0)\nltlcert-deterministic-part: 0\n"
     "--BODY--\nState: 0\n[0] 0\n--END--", 7, "no edge on letter 0"),
    ("HOA: v1\nStart: 0\nAP: 1 \"a\"\nAcceptance: 1 Inf(0)\nltlcert-deterministic-part: 1\n"
     "ltlcert-composed-epsilon: 0 1\n--BODY--\nState: 0\n[t] 0\n[0] 1\nState: 1\n[t] 1 {0}\n"
     "--END--", 8, "do not match its ε-edges"),
    # Counts and state numbers are bounded before any per-state table is built.
    ("HOA: v1\nStates: 99999999999\n\nStart: 0\nAcceptance: 1 Inf(0)\n--BODY--\n--END--\n",
     2, "number of states 99999999999 is too large .at most 100000 states"),
    ("HOA: v1\nStates: 1\nStart: 100000\nAcceptance: 1 Inf(0)\n--BODY--\n--END--", 3,
     "start state 100000 is too large"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\n--BODY--\nState: 100000\n--END--", 4,
     "state number 100000 is too large"),
    ("HOA: v1\nStates: 1 2\nAcceptance: 1 Inf(0)\n--BODY--\n--END--", 2,
     "States: takes one integer"),
    # The line of the offending token, not of the token after it.
    ("HOA: v1\nStates: 1\nStart: 0\nAP: 0\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n"
     "[t] 99999999999\n\n\nState: 1\n--END--\n", 8, "target state 99999999999 is too large"),
    ("HOA: v1\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[t] 0 {2147483648}\n\n--END--", 5,
     "acceptance set number 2147483648 is too large .HOA integers"),
    ("HOA: v1\nStates: 1\nStart: 0\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[t] 0\n"
     "State: 3\n[t] 0\n--END--", 8, "state 3 is out of range: States: declares 1"),
    # Acceptance sets: numbers below the declared count, at most 62 sets used.
    ("HOA: v1\nStates: 1\nStart: 0\nAcceptance: 1 Inf(0)\n--BODY--\nState: 0\n[t] 0 {0}\n"
     "[t] 0 {1}\n--END--", 8, "acceptance set 1 is out of range: Acceptance: declares 1"),
    ("HOA: v1\nStates: 1\nStart: 0\nAcceptance: 0 t\n--BODY--\nState: 0 {0}\n[t] 0\n"
     "--END--", 6, "acceptance set 0 is out of range: Acceptance: declares 0"),
    ("HOA: v1\nAcceptance: 63 " + "&".join(f"Inf({i})" for i in range(63)) +
     "\n--BODY--\n--END--", 2, "63 acceptance sets; at most 62"),
    # Each bound alone would allow a 100,000 × 2**16 dense table.
    ("HOA: v1\nStates: 1000\nStart: 0\nAP: 16 " + " ".join(f'"p{i}"' for i in range(16))
     + "\nAcceptance: 1 Inf(0)\n--BODY--\n--END--", 4, "1000 states × 2\\*\\*16 letters exceed"),
]


@pytest.mark.parametrize("text, line, message", BAD)
def test_bad_files_raise_hoa_error_with_line(text, line, message):
    with pytest.raises(HOAError, match=message) as info:
        from_hoa(text)
    assert info.value.line == line


_PIECES = ["HOA:", "v1", "States:", "Start:", "AP:", "Alias:", "Acceptance:", "acc-name:",
           "properties:", "ltlcert-deterministic-part:", "ltlcert-composed-epsilon:", "State:",
           "--BODY--", "--END--", "--ABORT--", "0", "1", "2", "3", "t", "f", '"a"', '"epsilon"',
           "@x", "Inf(0)", "Fin(0)", "[", "]", "{", "}", "(", ")", "!", "&", "|", "/*", "*/",
           "\n", "Buchi", "x-y"]


@settings(max_examples=300)
@given(st.sampled_from([to_hoa(translate("FG a | GF b")), to_hoa(translate("F(a & F b)"),
                                                                 keep_epsilon=True),
                        SPEC_AUT4_ALIASES, SPEC_AUT7]),
       st.lists(st.tuples(st.integers(0, 10_000), st.integers(0, 2),
                          st.sampled_from(_PIECES)), min_size=1, max_size=4))
def test_fuzzed_files_raise_only_hoa_errors(text, edits):
    tokens = text.replace("\n", " \n ").split(" ")
    for where, action, piece in edits:
        i = where % (len(tokens) + 1)
        if action == 0:
            tokens.insert(i, piece)
        elif tokens and action == 1:
            del tokens[i % len(tokens)]
        elif tokens:
            tokens[i % len(tokens)] = piece
    mutated = " ".join(tokens)
    try:
        aut = from_hoa(mutated)
    except HOAError as err:
        assert err.line is None or 1 <= err.line <= mutated.count("\n") + 1
    else:
        check_ldba(aut)


@st.composite
def random_ldbas(draw):
    """Random LDBAs straight from the tables (parts, ε-edges, marks, names)."""
    k, m = draw(st.integers(0, 2)), draw(st.integers(1, 2))
    n_n, n_d = draw(st.integers(0, 3)), draw(st.integers(1, 3))
    n, L = n_n + n_d, 1 << k
    rng = random.Random(draw(st.integers(0, 2**32)))
    nxt = np.array([[rng.randrange(n_n) if q < n_n else rng.randrange(n_n, n)
                     for _ in range(L)] for q in range(n)], dtype=np.int64).reshape(n, L)
    acc = np.zeros((m, n, L), bool)
    acc[:, n_n:, :] = np.array([[[rng.random() < 0.4 for _ in range(L)]
                                 for _ in range(n_d)] for _ in range(m)]).reshape(m, n_d, L)
    eps = tuple(tuple(sorted(rng.sample(range(n_n, n), rng.randint(0, n_d)))) if q < n_n else ()
                for q in range(n))
    names = draw(st.none() | st.just(tuple(rng.choice(['q"x"', "a\\b", "ß", str(q)])
                                           for q in range(n))))
    aut = LDBA(("a", "b")[:k], rng.randrange(n), nxt, acc, eps,
               np.arange(n) >= n_n, names)
    check_ldba(aut)
    return aut


@settings(max_examples=60)
@given(random_ldbas(), st.lists(lassos(("a", "b")), min_size=8, max_size=8))
def test_random_ldbas_round_trip_and_language(aut, words):
    for keep in (False, True):
        hoa = to_hoa(aut, keep_epsilon=keep)
        back = from_hoa(hoa)
        assert _same_ldba(back, aut)
        assert to_hoa(back, keep_epsilon=keep) == hoa
        other = from_hoa(_strip_ltlcert_headers(hoa))
        for prefix, loop in words:
            assert accepts(other, prefix, loop) == accepts(aut, prefix, loop)


def test_many_acceptance_sets_round_trip():
    # (target, marks) used to be packed into one int64: target · 2**62 overflowed.
    m, nxt = 62, np.array([[1, 2], [2, 0], [0, 1]])
    acc = np.fromfunction(lambda i, q, s: (i + q + s) % 3 == 0, (m, 3, 2), dtype=int)
    aut = LDBA(("a",), 0, nxt, acc, ((),) * 3, np.ones(3, bool))
    back = from_hoa(to_hoa(aut))
    assert np.array_equal(back.next, nxt) and np.array_equal(back.acc, acc)
