"""Hand-built LDBAs with hand-written annotations, independent of the translator/annotator.

``HandAnnotated`` implements the AnnotatedLDBA interface of coord/INTERFACES.md from b maps
given explicitly, so the environment tests check the environment alone.
"""

import numpy as np
import pytest

from ltlcert.automata import LDBA, check_ldba
from ltlcert.envs.workspace import Workspace

EX1_REGIONS = {"a": (-3.5, -2, -3.5, -2), "b": (2, 3.5, 2, 3.5)}
EX2_REGIONS = {"a": (-3, -1.5, -3, -1.5), "b": (-3, -1.5, 1.5, 3), "c": (2, 3.5, 1.5, 3),
               "d": (2, 3.5, -3, -1.5)}
EX3_CASE1 = {"a": (-4, -3, -3, -2), "b": (-4, -3, 1, 2), "d": (3, 4.5, 1.5, 3),
             "c": (-1, 1.5, -1, 3.5)}
EX3_CASE2 = dict(EX3_CASE1, c=(-4.5, -2.5, 0, 3))


class HandAnnotated:
    def __init__(self, ldba, b, trap, letters=None, b_eps=None):
        self.ldba = ldba
        k = len(ldba.aps)
        self.letters = np.ones(1 << k, bool) if letters is None else np.asarray(letters)
        self.b = np.asarray(b, bool) & self.letters
        self.trap = np.asarray(trap, bool)
        n_eps = len(ldba.eps_edges())
        self.b_eps = np.zeros((ldba.n_acc, n_eps), bool) if b_eps is None else np.asarray(b_eps)
        self.sweep = _sweep(ldba, self.letters)

    def marked(self):
        m = self.ldba.n_acc
        v = np.arange(1 << m)
        on = (v[:, None] >> np.arange(m)) & 1  # (2**m, m)
        return np.einsum("vi,iqs->vqs", on, self.b.astype(int)) > 0

    def next_v(self):
        m = self.ldba.n_acc
        full = (1 << m) - 1
        v = np.arange(1 << m)[:, None, None]
        nv = v & ~self.ldba.acc_bits()[None]
        return np.where(nv == 0, full, nv)

    def e_letters(self):
        return self.marked() & self.letters

    def e_cubes(self, q, v):
        full = (1 << len(self.ldba.aps)) - 1
        return [(int(s), full & ~int(s)) for s in np.flatnonzero(self.e_letters()[v, q])]


def _sweep(ldba, letters):
    """Algorithm 1's sweep by plain breadth-first search: 0 where q has an F_i edge on a
    realizable letter, k where q has a realizable edge to a state of sweep k − 1, −1 never."""
    m, n = ldba.n_acc, ldba.n_states
    out = np.full((m, n), -1)
    for i in range(m):
        level = {q for q in range(n) if any(ldba.acc[i, q, s] for s in np.flatnonzero(letters))}
        k = 0
        while level:
            for q in level:
                out[i, q] = k
            k += 1
            level = {q for q in range(n) if out[i, q] < 0 and any(
                out[i, ldba.next[q, s]] >= 0 for s in np.flatnonzero(letters))}
    return out


def phi3_hand(ws):
    """F(a & F d) | F(b & (!c U d)) over (a, b, c, d), regions disjoint (example 3 case 1):
    0 --a--> 1 ("F d"), 0 --b--> 2 ("!c U d, or start again"), 1, 2 --d--> 3 (accepting
    sink); 2 --c--> 0 loses the b-branch (a regression: sweep 1 → 2)."""
    A, B, C, D = 1, 2, 4, 8

    def step(q, s):
        if q == 3 or s & D and q in (1, 2) or s & D and s & (A | B):
            return 3
        if s & A and q in (0, 2):
            return 1
        if q == 0:
            return 2 if s & B and not s & C else 0
        if q == 2 and s & C:
            return 0
        return q
    nxt = _table(4, 4, step)
    acc = np.zeros((1, 4, 16), bool)
    acc[0, 3, :] = True
    ldba = LDBA(("a", "b", "c", "d"), 0, nxt, acc, ((),) * 4, np.ones(4, bool))
    check_ldba(ldba)
    b = acc.copy()
    b[0, 0, [A, B]] = b[0, 1, D] = b[0, 2, D] = True
    return HandAnnotated(ldba, b, np.zeros(4, bool), ws.realizable_letters("abcd"))


def _table(n, k, fn):
    return np.array([[fn(q, s) for s in range(1 << k)] for q in range(n)], dtype=np.int64)


def ex1_hand(ws):
    """F(a & F b): 0 --a--> 1 --b--> 2 (accepting sink); a∧b from 0 straight to 2."""
    A, B = 1, 2
    nxt = _table(3, 2, lambda q, s: {0: 2 if s == A | B else 1 if s & A else 0,
                                     1: 2 if s & B else 1, 2: 2}[q])
    acc = np.zeros((1, 3, 4), bool)
    acc[0, 2, :] = True
    ldba = LDBA(("a", "b"), 0, nxt, acc, ((), (), ()), np.ones(3, bool))
    check_ldba(ldba)
    b = acc.copy()
    b[0, 0, A] = True  # sweep 2 (a∧b is not in Σ_W, so 0's direct edge is not marked)
    b[0, 1, B] = b[0, 1, A | B] = True  # sweep 1
    return HandAnnotated(ldba, b, np.zeros(3, bool), ws.realizable_letters(("a", "b")))


def gfab_hand(ws):
    """GF a & GF b: one state, F_1 = edges reading a, F_2 = edges reading b (m = 2)."""
    nxt = np.zeros((1, 4), np.int64)
    acc = np.zeros((2, 1, 4), bool)
    acc[0, 0, [1, 3]] = True
    acc[1, 0, [2, 3]] = True
    ldba = LDBA(("a", "b"), 0, nxt, acc, ((),), np.ones(1, bool))
    check_ldba(ldba)
    return HandAnnotated(ldba, acc.copy(), np.zeros(1, bool), ws.realizable_letters(("a", "b")))


def until_hand(ws):
    """!c U d over aps (c, d): 0 --d--> 1 (accepting sink), 0 --c∧!d--> 2 (trap)."""
    C, D = 1, 2
    nxt = _table(3, 2, lambda q, s: {0: 1 if s & D else 2 if s & C else 0, 1: 1, 2: 2}[q])
    acc = np.zeros((1, 3, 4), bool)
    acc[0, 1, :] = True
    ldba = LDBA(("c", "d"), 0, nxt, acc, ((), (), ()), np.ones(3, bool))
    check_ldba(ldba)
    b = acc.copy()
    b[0, 0, [D, C | D]] = True
    return HandAnnotated(ldba, b, np.array([False, False, True]),
                         ws.realizable_letters(("c", "d")))


def fga_hand(ws):
    """FG a with an ε-edge: Q_N = {0} (loops on everything, ε → 1); Q_D = {1, 2}:
    1 --a--> 1 accepting, 1 --!a--> 2 (trap)."""
    nxt = _table(3, 1, lambda q, s: {0: 0, 1: 1 if s else 2, 2: 2}[q])
    acc = np.zeros((1, 3, 2), bool)
    acc[0, 1, 1] = True
    ldba = LDBA(("a",), 0, nxt, acc, ((1,), (), ()), np.array([False, True, True]))
    check_ldba(ldba)
    return HandAnnotated(ldba, acc.copy(), np.array([False, False, True]),
                         ws.realizable_letters(("a",)), b_eps=np.array([[True]]))


@pytest.fixture
def hand():
    """name -> (workspace, HandAnnotated)."""
    def make(name):
        if name == "ex1":
            ws = Workspace((-5, 5, -5, 5), EX1_REGIONS)
            return ws, ex1_hand(ws)
        if name == "gfab":
            ws = Workspace((-5, 5, -5, 5), EX1_REGIONS)
            return ws, gfab_hand(ws)
        if name in ("until1", "until2"):
            ws = Workspace((-5, 5, -5, 5), EX3_CASE1 if name == "until1" else EX3_CASE2)
            return ws, until_hand(ws)
        if name == "phi3":
            ws = Workspace((-5, 5, -5, 5), EX3_CASE1)
            return ws, phi3_hand(ws)
        if name == "fga":
            ws = Workspace((-5, 5, -5, 5), {"a": (1, 4, 1, 4), "b": (-4, -3, -4, -3)})
            return ws, fga_hand(ws)
        raise KeyError(name)
    return make
