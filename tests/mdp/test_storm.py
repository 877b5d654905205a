"""The Storm bridge: formulas with every LTL connective get Storm's Pmax = ltlcert's Pmax."""

import numpy as np
import pytest
import stormpy

from ltlcert.errors import LTLSyntaxError, ModelError
from ltlcert.ltl import parse
from ltlcert.mdp import FiniteMDP, pmax, random_mdp
from ltlcert.mdp.storm import storm_check, storm_formula, to_stormpy

# Each connective Storm 1.10 lacks (and the ones it has), alone and nested.
FORMULAS = [
    "a -> F b", "G(a -> F b)",                     # ->
    "G(a <-> b)", "F(a <-> X b)", "a <=> (b <-> c)",
    "G(a xor b)", "a U (b xor c)", "X(a ^ !c)",
    "a W b", "G(a -> (b W c))",
    "a R b", "F(a R !c)",
    "a M b", "F(b M (a | c))",
    "true U a", "F false | (G true & X a)", "G(a | true) -> F c",
    "!(a U b) & X(c || a)", "GF a -> GF b", "FG(a xor c)",
]


def labelled(n, seed):
    return random_mdp(n, choices=(1, 3), successors=2, aps=("a", "b", "c"),
                      label_prob=[0.3, 0.3, 0.2], absorbing=0.3, seed=seed)


@pytest.mark.parametrize("seed", [0, 1])
@pytest.mark.parametrize("formula", FORMULAS)
def test_storm_pmax_equals_ours(formula, seed):
    mdp = labelled(40, seed)
    expected = storm_check(mdp, f"Pmax=? [ {storm_formula(formula)} ]", precision=1e-10)
    np.testing.assert_allclose(pmax(mdp, formula).values, expected, rtol=0, atol=1e-6)


def test_values_are_not_all_trivial():
    # Guards the test above against formulas that are 0 or 1 everywhere on these models.
    mixed = 0
    for formula in FORMULAS:
        v = pmax(labelled(40, 0), formula).values
        mixed += bool(((v > 1e-9) & (v < 1 - 1e-9)).any() or len(set(v.round(6))) > 1)
    assert mixed >= len(FORMULAS) - 3


def test_formula_objects_and_storm_keywords_as_labels():
    text = storm_formula(parse('G("U" -> F "true") & F "A_1"'))
    assert text == '(G ((!"U") | (F "true"))) & (F "A_1")'
    assert stormpy.parse_properties(f"Pmax=? [ {text} ]")


@pytest.mark.parametrize("label", ["x y", "a.b", "1a"])
def test_label_storm_cannot_read_is_named(label):
    with pytest.raises(ModelError, match=f"label '{label}' cannot be written in Storm"):
        storm_formula(f'F "{label}"')


def test_bad_formula_raises_the_parsers_error():
    with pytest.raises(LTLSyntaxError, match="position"):
        storm_formula("a U")


def test_a_label_init_storm_would_overwrite_is_rejected():
    m = random_mdp(5, aps=("a",), seed=2)
    init = np.array([False, True, False, False, True])
    m = FiniteMDP(m.transitions, m.row_groups, {**m.labels, "init": init}, m.rewards)
    with pytest.raises(ModelError, match="label 'init'.*rename"):
        to_stormpy(m)
