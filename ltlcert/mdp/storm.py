"""Optional bridge to the Storm model checker (stormpy ≥ 2.0), for cross-checks (docs/design.md §13).

stormpy is imported lazily: nothing else in ltlcert needs it.
"""

from __future__ import annotations

import re

import numpy as np

from ltlcert.errors import ModelError
from ltlcert.ltl import (AP, And, Const, Equiv, Finally, Formula, Globally, Implies, Next, Not,
                         Or, Release, StrongRelease, Until, WeakUntil, Xor, parse, postorder)
from ltlcert.mdp.model import FiniteMDP

__all__ = ["to_stormpy", "storm_formula", "storm_check", "storm_environment"]

# Storm 1.10's LTL grammar (stormpy 2.0) has only ! & | X F G U, true/false and quoted labels
# (checked against stormpy.parse_properties): the other connectives are rewritten into them.
# {0}/{1} are the operands, already parenthesised unless atoms; every compound is bracketed
# so that Storm's own precedences never matter.
_STORM_TEMPLATES = {
    Not: "!{0}", Next: "X {0}", Finally: "F {0}", Globally: "G {0}",
    And: "{0} & {1}", Or: "{0} | {1}", Until: "{0} U {1}",
    Implies: "(!{0}) | {1}",
    Equiv: "({0} & {1}) | ((!{0}) & (!{1}))",
    Xor: "({0} & (!{1})) | ((!{0}) & {1})",
    Release: "!((!{0}) U (!{1}))",                 # l R r = ¬(¬l U ¬r)
    WeakUntil: "({0} U {1}) | (G {0})",            # l W r = (l U r) | G l
    StrongRelease: "{1} U ({0} & {1})",            # l M r = r U (l ∧ r)
}
# Storm's label syntax inside the quotes (others fail to parse, e.g. "x y", "a.b", "1a").
_STORM_LABEL = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def to_stormpy(mdp: FiniteMDP, *, all_initial: bool = False):
    """The same MDP as a ``stormpy.models.SparseMdp`` (float), with labels, rewards, "init".

    ``all_initial`` labels every state "init": Storm 1.10's LTL checker (stormpy 2.0) fails
    with "Invalid item count ... of state labeling" on models with unreachable states.
    """
    import stormpy
    from stormpy.datastructures import BitVector, SparseMatrixBuilder
    from stormpy.models import (SparseMdp, SparseModelComponents, SparseRewardModel,
                                StateLabeling)

    t = mdp.transitions
    rows, cols, vals = mdp.entry_rows(), t.indices, t.data
    if mdp.n_states and not (cols == mdp.n_states - 1).any():
        # Storm's LTL checker infers the state count from the last column that has an entry
        # ("Invalid item count of state labeling"): give the last column an explicit 0 entry.
        last = mdp.n_choices - 1
        pos = int(t.indptr[last + 1])
        rows, cols, vals = (np.insert(rows, pos, last), np.insert(cols, pos, mdp.n_states - 1),
                            np.insert(vals, pos, 0.0))
    builder = SparseMatrixBuilder[float](rows=mdp.n_choices, columns=mdp.n_states,
                                         entries=rows.size, has_custom_row_grouping=True,
                                         row_groups=mdp.n_states)
    builder.add_next_values(rows, cols, vals, mdp.row_groups[:-1])
    labeling = StateLabeling(mdp.n_states)
    init = np.ones(mdp.n_states, bool) if all_initial else _mask(mdp.n_states, mdp.initial)
    if "init" in mdp.labels and not np.array_equal(mdp.labels["init"], init):
        # Storm's initial states are its "init" states: the label would be overwritten.
        raise ModelError("the MDP has a label 'init', which Storm reserves for the initial "
                         "states; rename the label")
    for name, states in {**mdp.labels, "init": init}.items():
        labeling.add_label(name)
        labeling.set_states(name, BitVector(mdp.n_states, np.flatnonzero(states).tolist()))
    rewards = {name: SparseRewardModel[float](optional_state_action_reward_vector=r.tolist())
               for name, r in mdp.rewards.items()}
    matrix = builder.build(mdp.n_choices, mdp.n_states, mdp.n_states)
    components = SparseModelComponents[float](transition_matrix=matrix, state_labeling=labeling,
                                              reward_models=rewards)
    del stormpy
    return SparseMdp[float](components)


def _mask(n: int, idx: np.ndarray) -> np.ndarray:
    m = np.zeros(n, dtype=bool)
    m[idx] = True
    return m


def storm_formula(ltl: str | Formula) -> str:
    """LTL (Spot-syntax text, or a parsed Formula) → Storm's path-formula syntax.

    The formula goes through ltlcert's parser, and each connective Storm lacks is rewritten
    (``_STORM_TEMPLATES``): ``a -> b`` as ``!a | b``, ``<->``/``xor`` as disjunctions of
    conjunctions, ``R``/``W``/``M`` through ``U`` and ``G``. These rewrites copy operands, so
    nested ``<->``/``xor``/``W`` grow the text exponentially in their nesting depth.

    Raises
    ------
    LTLSyntaxError
        If the text does not parse.
    ModelError
        For a label Storm cannot read (it must be an identifier: letters, digits, ``_``).
    """
    formula = parse(ltl) if isinstance(ltl, str) else ltl
    text: dict[Formula, str] = {}
    for node in postorder(formula):       # children first: iterative, any depth
        text[node] = _storm_node(node, text)
    return text[formula]


def _storm_node(node: Formula, text: dict[Formula, str]) -> str:
    if isinstance(node, Const):
        return "true" if node.value else "false"
    if isinstance(node, AP):
        if not _STORM_LABEL.match(node.name):
            raise ModelError(f"label {node.name!r} cannot be written in Storm's formula syntax "
                             "(labels there are identifiers: letters, digits, '_')")
        return f'"{node.name}"'
    operands = [text[c] if isinstance(c, (AP, Const)) else f"({text[c]})"
                for c in node.children]
    return _STORM_TEMPLATES[type(node)].format(*operands)


def storm_environment(precision: float = 1e-10, *, relative: bool = False):
    """A sound Storm environment with the given (absolute by default) precision."""
    import stormpy

    env = stormpy.environments.sound()
    min_max = env.solver().min_max()
    min_max.precision = stormpy.Rational(precision)
    min_max.relative_termination_criterion = relative
    return env


def storm_check(model, prop: str, *, precision: float = 1e-10, relative: bool = False) -> np.ndarray:
    """Values of a Storm property (for example ``Pmax=? [ F "a" ]``) for every state.

    A FiniteMDP is converted with every state initial (see :func:`to_stormpy`).
    """
    import stormpy

    if isinstance(model, FiniteMDP):
        model = to_stormpy(model, all_initial=True)
    properties = stormpy.parse_properties(prop)
    if not properties:
        raise ModelError(f"Storm could not parse the property {prop!r}")
    result = stormpy.model_checking(model, properties[0],
                                    environment=storm_environment(precision, relative=relative))
    return np.asarray(result.get_value_vector(), dtype=np.float64)
