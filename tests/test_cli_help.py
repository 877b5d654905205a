"""Every subcommand's --help: no reStructuredText markup, and every argument documented
(issue 15 item 8)."""

import argparse

import pytest

from ltlcert.cli import build_parser
from ltlcert.commands._text import plain, table


def _parsers(parser, path=("ltlcert",)):
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from _parsers(sub, path + (name,))


PARSERS = list(_parsers(build_parser()))


def test_every_subcommand_is_walked():
    names = {" ".join(p) for p, _ in PARSERS}
    assert {"ltlcert train", "ltlcert evaluate", "ltlcert plot", "ltlcert reproduce",
            "ltlcert audit", "ltlcert crossval", "ltlcert mdp pmax",
            "ltlcert mdp discounted", "ltlcert translate", "ltlcert abstract"} <= names


@pytest.mark.parametrize("path, parser", PARSERS, ids=[" ".join(p) for p, _ in PARSERS])
def test_help_has_no_markup_and_documents_every_argument(path, parser):
    text = parser.format_help()
    for mark in ("``", ":class:`", ":func:`", ":mod:`", ":data:`", ":meth:`"):
        assert mark not in text, f"{' '.join(path)} --help shows {mark}"
    undocumented = [a.option_strings[0] if a.option_strings else a.dest
                    for a in parser._actions
                    if a.help != argparse.SUPPRESS and not (a.help or "").strip()]
    assert not undocumented, f"{' '.join(path)}: no help for {undocumented}"


def test_plain_removes_roles_and_literals():
    assert plain("see ``ltlcert.rl.evaluate`` and :class:`~ltlcert.envs.gym.LtlcertCarEnv`, "
                 ":func:`ltlcert.rl.train.train` or :ref:`the table <tab>`") == \
        "see ltlcert.rl.evaluate and LtlcertCarEnv, ltlcert.rl.train.train or the table"
    assert plain(None) is None and plain("a `b` c") == "a `b` c"


def test_table_aligns_and_formats_cells():
    assert table(["name", "x", "ok"], [["a", 0.30000000000000004, True], ["bb", None, False]]
                 ).splitlines() == ["  name    x   ok",
                                    "  ----  ---  ---",
                                    "  a     0.3  yes",
                                    "  bb      –   no"]
