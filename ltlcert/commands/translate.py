"""``ltlcert translate FORMULA``: print the LDBA of an LTL formula (optionally annotated).

Examples
--------
``ltlcert translate "F(a & F b)" --format hoa``
``ltlcert translate "F(a & F b)" --annotate --exclusive-ap a,b --format text``
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from ltlcert.automata.budget import MAX_SECONDS, MAX_WORK
from ltlcert.errors import LtlcertError

__all__ = ["register", "run", "render"]

FORMATS = ("hoa", "dot", "json", "text")


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "translate", help="translate an LTL formula into an LDBA and print it",
        description="Translate an LTL formula (Spot syntax) into a limit-deterministic Büchi "
                    "automaton and print it on stdout.")
    p.add_argument("formula", metavar="FORMULA", help='LTL formula, e.g. "F(a & F b)"')
    p.add_argument("--format", choices=FORMATS, default="hoa", help="output format (hoa)")
    p.add_argument("--max-states", type=int, default=10_000, metavar="N",
                   help="bound on the states of intermediate automata (10000)")
    p.add_argument("--max-work", type=int, default=MAX_WORK, metavar="N",
                   help=f"bound on the translation's steps, edges built or visited "
                        f"({MAX_WORK})")
    p.add_argument("--max-seconds", type=float, default=MAX_SECONDS, metavar="S",
                   help=f"wall-clock bound on the translation ({MAX_SECONDS:g})")
    p.add_argument("--annotate", action="store_true",
                   help="add Algorithm 1's marks, traps and sweeps (text, json, dot)")
    p.add_argument("--exclusive-ap", action="append", default=[], metavar="a,b,...",
                   help="at most one of these propositions holds in any letter; restricts the "
                        "realizable letters used by --annotate (repeatable)")
    p.add_argument("--keep-epsilon", action="store_true",
                   help="HOA only: keep ε-edges as the proposition 'epsilon'")
    p.set_defaults(func=run)


def _letters(aut, groups: list[str]) -> np.ndarray | None:
    from ltlcert.automata.annotate import exclusive_letters

    if not groups:
        return None
    parsed = [[p.strip() for p in g.split(",") if p.strip()] for g in groups]
    for group in parsed:
        for p in group:
            if p not in aut.aps:
                raise LtlcertError(f"--exclusive-ap names {p!r}, which is not a proposition of "
                                   f"the formula (its propositions: {', '.join(aut.aps)})")
    return exclusive_letters(aut.aps, parsed)


def render(aut, fmt: str, annotation=None, *, keep_epsilon: bool = False) -> str:
    """The automaton (and its annotation) in one of :data:`FORMATS`."""
    if fmt == "hoa":
        from ltlcert.automata.hoa import to_hoa

        return to_hoa(aut, keep_epsilon=keep_epsilon)
    if fmt == "dot":
        from ltlcert.automata.dot import to_dot

        return to_dot(aut, annotation)
    if fmt == "json":
        from ltlcert.automata.text import to_json

        from ltlcert.outputs import with_schema

        return json.dumps(with_schema("automaton", to_json(aut, annotation)), indent=2)
    from ltlcert.automata.text import to_text

    return to_text(aut, annotation)


def run(args: argparse.Namespace) -> int:
    from ltlcert.automata.annotate import annotate
    from ltlcert.automata.translate import translate

    if args.exclusive_ap and not args.annotate:
        raise LtlcertError("--exclusive-ap only affects --annotate; add --annotate")
    if args.keep_epsilon and args.format != "hoa":
        raise LtlcertError(f"--keep-epsilon applies to --format hoa, not {args.format}")
    if args.annotate and args.format == "hoa":
        raise LtlcertError("HOA has no place for the annotation; use --format text, json or "
                           "dot with --annotate")
    aut = translate(args.formula, max_states=args.max_states, max_work=args.max_work,
                    max_seconds=args.max_seconds)
    annotation = annotate(aut, _letters(aut, args.exclusive_ap)) if args.annotate else None
    text = render(aut, args.format, annotation, keep_epsilon=args.keep_epsilon)
    print(text if text.endswith("\n") else text + "\n", end="")
    return 0
