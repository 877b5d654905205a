"""LTL → LDBA on formulas from the literature: prints a Markdown table.

Columns: automaton states (all, and without the rejecting sinks, which Owl omits), whether
the result is deterministic, the number m of acceptance sets, the translation time (best of
``--repeat`` runs, milliseconds), Owl's published LDBA size where known, and Spot 2.13's
sizes, computed here (``spottl``): its default ``ltl2tgba`` automaton (transition-based
generalized Büchi, nondeterministic, no sink: a lower reference for any LDBA) and its
deterministic one (``spot.translate(f, "deterministic", "generic")``, any acceptance; both
without the rejecting sink, like "w/o sink"), with whether Spot proves ours equivalent
(``spot.are_equivalent``).

Usage: ``python benchmarks/translate.py [--repeat 5]``
"""

from __future__ import annotations

import argparse
import time

from ltlcert.automata import annotate, check_ldba, translate
from ltlcert.automata.catalog import LITERATURE


def spot_columns(formula: str, aut) -> str:
    import spot

    from ltlcert.automata import to_hoa

    f = spot.formula(formula)
    tgba = spot.translate(f)
    det = spot.translate(f, "deterministic", "generic")
    same = "yes" if spot.are_equivalent(spot.automaton(to_hoa(aut)), f) else "**NO**"
    return f"{tgba.num_states()} | {det.num_states()} | {same}"


def row(entry, repeat: int) -> str:
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        aut = translate(entry.formula)
        best = min(best, time.perf_counter() - start)
    check_ldba(aut)
    live = aut.n_states - int(annotate(aut).trap.sum())
    owl = "" if entry.owl is None else str(entry.owl)
    det = "yes" if aut.is_deterministic else "no (ε)"
    formula = entry.formula.replace("|", "\\|")  # a bare | would end the table cell
    return (f"| {entry.name} | `{formula}` | {aut.n_states} | {live} | {det} | "
            f"{aut.n_acc} | {best * 1e3:.1f} | {owl} | {spot_columns(entry.formula, aut)} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    print("| pattern | formula | states | w/o sink | deterministic | m | ms | Owl | "
          "Spot TGBA | Spot det. | ≡ (Spot) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for entry in LITERATURE:
        print(row(entry, args.repeat))


if __name__ == "__main__":
    main()
