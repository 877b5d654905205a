"""Exact acceptance of lasso words ``prefix · loop^ω`` by an LDBA (with ε-edges).

The product of the automaton with the positions of the lasso is a finite graph: nodes
(q, i) for positions i of ``prefix + loop``; a letter edge (q, i) → (δ(q, w_i), i+1) (the last
position wraps to the loop's start) carrying the marks of (q, w_i); an ε-edge (q, i) → (q', i)
(ε is taken before the letter at position i is read). The word is accepted iff some SCC
reachable from (q_0, 0) has internal letter edges from every acceptance set F_i — such an SCC
lies in the loop part, and an accepting run is a path into it followed by a cycle through all
those edges.
"""

from __future__ import annotations

from typing import Collection, Sequence

import numpy as np
from ltlcert.automata.explicit import reachable, strong_components
from ltlcert.automata.ldba import LDBA, letter_of
from ltlcert.ltl.semantics import check_letters

__all__ = ["accepts"]


def accepts(aut: LDBA, prefix: Sequence[Collection[str]], loop: Sequence[Collection[str]]
            ) -> bool:
    """Whether ``aut`` accepts ``prefix · loop^ω``.

    Parameters
    ----------
    aut : LDBA
    prefix, loop : sequences of sets of AP names
        The lasso word; ``loop`` must be non-empty. Names outside ``aut.aps`` are ignored
        (the automaton reads the projection of the word onto its propositions). A ``str``
        letter raises ``TypeError``, as in :func:`ltlcert.ltl.holds`.

    Returns
    -------
    bool
        Exact (transition-based generalized Büchi acceptance with ε-edges).

    Example
    -------
    >>> from ltlcert.automata.translate import translate
    >>> accepts(translate("F(a & F b)"), [{"a"}], [{"b"}])
    True
    """
    from ltlcert.errors import AutomatonError

    if len(loop) == 0:
        raise AutomatonError("a lasso needs a non-empty loop")
    # The same letter check as ltl.holds, so both reject a str letter alike.
    check_letters(prefix, "prefix")
    check_letters(loop, "loop")
    known = set(aut.aps)
    word = np.array([letter_of(aut.aps, known.intersection(x)) for x in [*prefix, *loop]],
                    dtype=np.int64)
    n, L, p = aut.n_states, len(word), len(prefix)
    nxt_pos = np.arange(1, L + 1)
    nxt_pos[-1] = p
    node = lambda q, i: q * L + i  # noqa: E731
    q_idx, i_idx = np.divmod(np.arange(n * L), L)
    src = [np.arange(n * L)]
    dst = [node(aut.next[q_idx, word[i_idx]], nxt_pos[i_idx])]
    eps = aut.eps_edges()
    if eps.size:
        e_src = node(np.repeat(eps[:, 0], L), np.tile(np.arange(L), len(eps)))
        e_dst = node(np.repeat(eps[:, 1], L), np.tile(np.arange(L), len(eps)))
        src.append(e_src)
        dst.append(e_dst)
    src, dst = np.concatenate(src), np.concatenate(dst)
    reach = reachable(n * L, src, dst, node(aut.initial, 0))
    comp = strong_components(n * L, src, dst)
    # Letter edges: exactly the first n*L entries of src/dst, one per node.
    lsrc = np.arange(n * L)
    ldst = dst[: n * L]
    internal = reach & (comp[lsrc] == comp[ldst])
    marks = aut.acc_bits()[q_idx, word[i_idx]]
    covered = np.zeros(n * L, dtype=np.int64)
    np.bitwise_or.at(covered, comp[lsrc[internal]], marks[internal])
    return bool((covered == (1 << aut.n_acc) - 1).any())
