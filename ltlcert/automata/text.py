"""Readable listings of LDBAs (and of their annotation): plain text and JSON.

An annotation is an :class:`~ltlcert.automata.annotate.AnnotatedLDBA` (Algorithm 1's b_i
maps, traps, E-sets per V over the realizable letters Σ_W); only its documented attributes
are used: ``ldba``, ``letters``, ``b``, ``b_eps``, ``sweep``, ``trap``, ``syntactic_trap``,
``full`` and ``e_cubes(q, v)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ltlcert.automata.guards import Cube, cubes_of, guard_to_string
from ltlcert.automata.ldba import LDBA

__all__ = ["Edge", "edge_groups", "to_text", "to_json"]


@dataclass(frozen=True)
class Edge:
    """One drawn edge: the letters of ``source`` that lead to ``target`` with the same marks.

    ``acc`` and ``b`` are bitmasks over the acceptance sets (bit i: F_i, resp. b_i). An
    ε-edge has ``eps=True`` and no letters.
    """

    source: int
    target: int
    letters: np.ndarray | None
    acc: int
    b: int
    eps: bool = False

    def cubes(self) -> list[Cube]:
        return [] if self.letters is None else cubes_of(self.letters)


def _bits(table: np.ndarray) -> np.ndarray:
    """Σ_i 2**i · table[i] for a stacked (m, ...) bool table."""
    weights = (1 << np.arange(table.shape[0], dtype=np.int64)).reshape(-1, *[1] * (table.ndim - 1))
    return (table.astype(np.int64) * weights).sum(axis=0)


def edge_groups(aut: LDBA, annotation=None) -> list[list[Edge]]:
    """Edges of every state, grouped by (target, acceptance marks, b marks), sorted.

    Returns
    -------
    list (length n) of list of Edge
        Letter edges first (by target, marks), then ε-edges.
    """
    acc = aut.acc_bits()
    b = _bits(annotation.b) if annotation is not None else np.zeros_like(acc)
    eps_b = _bits(annotation.b_eps) if annotation is not None else None
    eps_index = {tuple(map(int, e)): j for j, e in enumerate(aut.eps_edges())}
    out = []
    for q in range(aut.n_states):
        # Unique (target, marks, b) rows: packing them into one int64 would overflow for
        # large m. Rows sort by target, then marks, then b.
        rows = np.stack([aut.next[q].astype(np.int64), acc[q], b[q]], axis=1)
        edges = [Edge(q, int(t), (rows == (t, mk, bb)).all(axis=1), int(mk), int(bb))
                 for t, mk, bb in np.unique(rows, axis=0)]
        for t in aut.eps[q]:
            mark = int(eps_b[eps_index[(q, t)]]) if eps_b is not None else 0
            edges.append(Edge(q, t, None, 0, mark, eps=True))
        out.append(edges)
    return out


def _sets(mask: int, m: int) -> list[int]:
    return [i for i in range(m) if mask >> i & 1]


def _v_string(v: int, m: int) -> str:
    """V as the bit string V[0] V[1] ... (V[i] = bit i)."""
    return "".join(str(v >> i & 1) for i in range(m))


def to_text(aut: LDBA, annotation=None) -> str:
    """A listing of states (name, part N/D), edges with Spot guards and marks.

    With an annotation: Σ_W, b_i marks on edges (``b{i}``), traps (exact and syntactic),
    Algorithm 1's sweep per acceptance set, and the guard of E for every (q, V).
    """
    m, aps = aut.n_acc, aut.aps
    det = "deterministic" if aut.is_deterministic else "limit-deterministic"
    lines = [f"{det} LDBA over ({', '.join(aps)}): {aut.n_states} states, initial "
             f"{aut.initial}, {m} acceptance set{'s' if m != 1 else ''}"]
    if annotation is not None:
        lines.append(f"realizable letters Σ_W: {guard_to_string(cubes_of(annotation.letters), aps)}")
    for q, edges in enumerate(edge_groups(aut, annotation)):
        part = "D" if aut.in_deterministic_part[q] else "N"
        flags = [part] + (["initial"] if q == aut.initial else [])
        if annotation is not None:
            if annotation.trap[q]:
                flags.append("trap")
            if annotation.syntactic_trap[q] != annotation.trap[q]:
                flags.append("syntactic trap" if annotation.syntactic_trap[q]
                             else "not a syntactic trap")
            flags.append("sweep " + ",".join(str(int(x)) for x in annotation.sweep[:, q]))
        name = f' "{aut.name(q)}"' if aut.state_names else ""
        lines.append(f"State {q}{name} [{', '.join(flags)}]")
        for e in edges:
            guard = "ε" if e.eps else guard_to_string(e.cubes(), aps)
            acc = f" {{{','.join(map(str, _sets(e.acc, m)))}}}" if e.acc else ""
            mark = f" b{{{','.join(map(str, _sets(e.b, m)))}}}" if e.b else ""
            lines.append(f"  [{guard}] → {e.target}{acc}{mark}")
        if annotation is not None:
            for v in range(1, annotation.full + 1):
                cubes = annotation.e_cubes(q, v)
                if cubes:
                    lines.append(f"  E(V={_v_string(v, m)}): {guard_to_string(cubes, aps)}")
    return "\n".join(lines) + "\n"


def to_json(aut: LDBA, annotation=None) -> dict:
    """A JSON-serialisable description (plain ints, strs, bools, lists, dicts).

    Keys: ``aps``, ``initial``, ``n_states``, ``n_acc``, ``deterministic`` and ``states`` (a
    list with ``id``, ``name``, ``part`` "N"/"D", ``edges``: ``target``, ``guard`` (Spot),
    ``cubes`` ([[pos, neg], ...]), ``letters``, ``acc``; ``eps``: ε-targets). With an
    annotation also ``realizable`` (guard and letters), and per state ``trap``,
    ``syntactic_trap``, ``sweep``, per edge ``b``, and ``e_sets`` {V bit string: guard}.
    """
    m, aps = aut.n_acc, aut.aps
    out: dict = {"aps": list(aps), "initial": int(aut.initial), "n_states": aut.n_states,
                 "n_acc": m, "deterministic": bool(aut.is_deterministic), "states": []}
    if annotation is not None:
        out["realizable"] = {"guard": guard_to_string(cubes_of(annotation.letters), aps),
                             "letters": [int(x) for x in np.flatnonzero(annotation.letters)]}
    for q, edges in enumerate(edge_groups(aut, annotation)):
        state: dict = {"id": q, "name": aut.name(q),
                       "part": "D" if aut.in_deterministic_part[q] else "N",
                       "edges": [], "eps": []}
        for e in edges:
            item: dict = {"target": e.target}
            if annotation is not None:
                item["b"] = _sets(e.b, m)
            if e.eps:
                state["eps"].append(item)
                continue
            cubes = e.cubes()
            item.update(guard=guard_to_string(cubes, aps), cubes=[list(c) for c in cubes],
                        letters=[int(x) for x in np.flatnonzero(e.letters)],
                        acc=_sets(e.acc, m))
            state["edges"].append(item)
        if annotation is not None:
            state.update(trap=bool(annotation.trap[q]),
                         syntactic_trap=bool(annotation.syntactic_trap[q]),
                         sweep=[int(x) for x in annotation.sweep[:, q]],
                         e_sets={_v_string(v, m): guard_to_string(annotation.e_cubes(q, v), aps)
                                 for v in range(1, annotation.full + 1)})
        out["states"].append(state)
    return out
