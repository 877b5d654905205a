"""Issue 29, items 2 and 3: a solver never returns a wrong answer silently. A result whose
certified bound exceeds what was asked for raises or says it did not converge, and values
that would overflow are refused before solving."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from ltlcert.certify.exact import optimal_policy
from ltlcert.cli import main
from ltlcert.errors import ModelError
from ltlcert.mdp.drn import write_drn
from ltlcert.mdp.model import FiniteMDP
from ltlcert.mdp.solve import solve_discounted


def _two_state_mdp():
    """State 0: choice 0 (reward 0) or choice 1 (reward 1), both self-loops; state 1: one
    self-loop of reward 2 (it sets the scale of optimal_policy's default tie tolerance)."""
    trans = sp.csr_matrix(np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]))
    return FiniteMDP(trans, np.array([0, 2, 3]), {}, {"r": np.array([0.0, 1.0, 2.0])},
                     np.array([0]))


def test_optimal_policy_near_gamma_one_raises_instead_of_a_wrong_policy():
    mdp = _two_state_mdp()
    gamma = 1.0 - 1.7e-9
    # Before the fix: policy [0, 2] (value 0 in state 0, the optimum is 1/(1 - gamma)) came
    # back with error_bound ~1e9 and no error.
    with pytest.raises(ModelError, match="certified error bound .* exceeds"):
        optimal_policy(mdp, mdp.rewards["r"], gamma)
    good = optimal_policy(mdp, mdp.rewards["r"], 0.99)
    assert good.policy.tolist() == [1, 2] and good.error_bound < 1e-3


def test_value_iteration_below_the_rounding_floor_reports_not_converged(tmp_path, capsys):
    # Every choice moves to either state with probability 1/2: the MacQueen bounds close
    # after one sweep, and what remains is the rounding floor ~ ulp(v*) / (1 - gamma) > tol.
    half = sp.csr_matrix(np.full((3, 2), 0.5))
    mdp = FiniteMDP(half, np.array([0, 2, 3]), {}, {"r": np.array([0.0, 1.0, 2.0])},
                    np.array([0]))
    res = solve_discounted(mdp, "r", 0.99999, method="vi", tol=1e-12)
    assert res.error_bound > 1e-12 and res.converged is False
    assert solve_discounted(mdp, "r", 0.9, tol=1e-6).converged is True
    path = tmp_path / "m.drn"
    write_drn(mdp, path)
    capsys.readouterr()
    code = main(["mdp", "discounted", str(path), "--reward", "r", "--gamma", "0.99999",
                 "--tol", "1e-12", "--json"])
    out, err = capsys.readouterr()
    assert code == 1 and '"converged": false' in out
    assert err.count("\n") == 1 and "not converged" in err


@pytest.mark.parametrize("method", ["vi", "pi", "lp"])
def test_rewards_that_would_overflow_are_refused(method):
    mdp = _two_state_mdp()
    big = np.array([0.0, 1e308, 1.0])
    with pytest.raises(ModelError, match="near float overflow"):
        solve_discounted(mdp, big, 0.9, method=method)
    with pytest.raises(ModelError, match="NaN or infinite"):
        solve_discounted(mdp, np.array([0.0, np.nan, 1.0]), 0.9, method=method)
