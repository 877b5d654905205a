"""Theorem audit, hypothesis checks, counterexample search and cross-validation (docs/design.md §12).

See proofs/theorem.md for the statements these modules check.
"""

from ltlcert.certify.audit import Instance, audit_instance, instance_from_mdp
from ltlcert.certify.paper import audit, audit_config
from ltlcert.certify.potential_bound import PotentialBound, potential_bound
from ltlcert.certify.reward import PotentialReward, ShapedReward, potential_reward, shaped_reward

__all__ = ["Instance", "audit", "audit_config", "audit_instance", "instance_from_mdp",
           "ShapedReward", "shaped_reward", "PotentialReward", "potential_reward",
           "PotentialBound", "potential_bound"]
