"""Issue 29, item 4: the translation budget covers parsing and simplification, and the
input's length and depth are bounded before they are paid for."""

from __future__ import annotations

import time

import pytest

from ltlcert.automata.translate import MAX_DEPTH, translate
from ltlcert.cli import main
from ltlcert.errors import LTLSyntaxError, TranslationLimitError
from ltlcert.ltl.parser import MAX_FORMULA_LENGTH, parse


def _nested(depth: int) -> str:
    return "(" * depth + "a" + " & b)" * depth


def test_a_deep_formula_is_refused_before_its_quadratic_ordering():
    start = time.process_time()
    with pytest.raises(TranslationLimitError, match=f"nested 5001 deep after simplification; "
                                                    f"at most {MAX_DEPTH}"):
        translate(_nested(5000))            # 40 s of CPU before the fix
    assert time.process_time() - start < 5


def test_parsing_is_paid_from_max_work():
    start = time.process_time()
    with pytest.raises(TranslationLimitError, match="parsing the formula needs more than "
                                                    "max_work=1000 steps"):
        translate(_nested(2000), max_work=1000, max_seconds=1)    # 5.6 s before the fix
    assert time.process_time() - start < 1


def test_simplification_is_paid_from_max_work_and_the_clock():
    with pytest.raises(TranslationLimitError, match="simplifying the formula needs more than "
                                                    "max_work=1400"):
        translate(_nested(200), max_work=1400)      # 1,201 characters, 402 distinct nodes
    with pytest.raises(TranslationLimitError, match="ordering the formula's operands needs"):
        translate(_nested(200), max_work=12_000)    # 20,000 steps: 200 nodes x 100 deep
    with pytest.raises(TranslationLimitError, match="max_seconds=1e-06"):
        translate(_nested(200), max_seconds=1e-6)


def test_a_megabyte_formula_is_refused_before_parsing(capsys):
    text = " & ".join(f"p{i % 10}" for i in range(200_000))       # 1.4 MB: exit 0 in 8 s
    start = time.process_time()
    with pytest.raises(LTLSyntaxError, match=f"at most {MAX_FORMULA_LENGTH} are parsed"):
        parse(text)
    assert main(["translate", text]) == 2
    err = capsys.readouterr().err
    assert time.process_time() - start < 1
    # the message shows a window of the formula, not all of it
    assert len(err) < 400 and "at most 100000 are parsed" in err


def test_syntax_errors_of_short_formulas_show_the_whole_formula():
    with pytest.raises(LTLSyntaxError) as info:
        parse("a & & b")
    assert str(info.value) == "expected a formula but found '&' at position 4\n  a & & b\n      ^"
    with pytest.raises(LTLSyntaxError) as info:
        parse("a & " * 50 + "& b")
    lines = str(info.value).splitlines()
    assert lines[1].startswith("  ...") and lines[1].endswith("& b")
    assert lines[1][lines[2].index("^")] == "&" and len(lines[1]) < 140
