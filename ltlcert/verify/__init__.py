"""Certified controllers: sound closed-loop abstractions of a policy on the continuous car.

One module per job, importing only from below (envs, automata, rl):

* :mod:`~ltlcert.verify.intervals` — interval arithmetic (products, cos/sin of an interval);
* :mod:`~ltlcert.verify.network_bounds` — the actor bounded over boxes of the state (IBP,
  CROWN), observation map and float32 rounding included;
* :mod:`~ltlcert.verify.successors` — the car step over-approximated over a box of states ×
  a box of actions (RK4, Euler, exact arc);
* :mod:`~ltlcert.verify.controllers` — what a controller provides: sound action bounds over a
  box and its actions for simulation (a trained actor, a hand-written pursuit law);
* :mod:`~ltlcert.verify.partition` — the boxes (leaves of a refined grid) and which of them a
  box meets;
* :mod:`~ltlcert.verify.abstraction` — boxes × automaton states → nondeterministic multi-step
  transitions (the policy re-bounded at every step);
* :mod:`~ltlcert.verify.fixpoint` — bounded attractor (co-safety) and nested Büchi fixed point;
* :mod:`~ltlcert.verify.refine` — the certification loop: abstraction, fixed point,
  refinement within a budget (:func:`~ltlcert.verify.refine.certify_controller`);
* :mod:`~ltlcert.verify.certificate` — the simulation check, JSON and heat maps.

The method and its soundness arguments: ``docs/certified_controllers.md``.
"""
