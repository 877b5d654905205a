"""Finite MDPs: sparse model, DRN files, product with an LDBA, exact solvers (docs/design.md §12).

Public API: :class:`FiniteMDP`, :func:`product` / :class:`ProductMDP`, :func:`pmax`,
:func:`solve_discounted`, :func:`evaluate_policy`, :func:`max_reachability`, the qualitative
functions of :mod:`ltlcert.mdp.qualitative`, :func:`read_drn` / :func:`write_drn`.
"""

from ltlcert.mdp.checking import PmaxResult, evaluate_policy, pmax
from ltlcert.mdp.drn import read_drn, write_drn
from ltlcert.mdp.generate import random_mdp
from ltlcert.mdp.model import FiniteMDP
from ltlcert.mdp.product import ProductMDP, product
from ltlcert.mdp.qualitative import (EndComponents, accepting_end_components,
                                     maximal_end_components, prob0_max, prob0_min, prob1_max,
                                     prob1_min)
from ltlcert.mdp.reach import ReachResult, max_reachability
from ltlcert.mdp.solve import SolveResult, solve_discounted

__all__ = [
    "FiniteMDP", "ProductMDP", "product", "pmax", "PmaxResult", "evaluate_policy",
    "solve_discounted", "SolveResult", "max_reachability", "ReachResult", "EndComponents",
    "maximal_end_components", "accepting_end_components", "prob0_max", "prob1_max",
    "prob0_min", "prob1_min", "read_drn", "write_drn", "random_mdp",
]
