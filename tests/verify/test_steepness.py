"""``ltlcert.verify.steepness.local_gain``: zero for a constant law, small for the pursuit law,
large for a network whose steering switches across a thin layer."""

import numpy as np
import torch

from ltlcert.envs.task import make_task
from ltlcert.envs.workspace import Workspace
from ltlcert.rl.networks import BatchedMLP
from ltlcert.verify.controllers import HeadingController, PolicyController, PursuitController
from ltlcert.verify.steepness import local_gain


def _task():
    return make_task("F a", Workspace((-5, 5, -5, 5), {"a": (2.0, 4.5, -4.5, 4.5)}))


STARTS = np.array([[-4.0, 0.0, 0.5], [-3.0, 2.0, -1.0], [0.0, -3.0, 2.0]])


def test_a_constant_law_has_zero_gain():
    class Constant(HeadingController):
        def action_bounds(self, lo, hi, q, v):
            a = np.tile([0.5, 0.2], (len(lo), 1))
            return a, a

        def actions(self, obs, states, q, v):
            return np.tile([0.5, 0.2], (len(states), 1))

    g = local_gain(Constant({0: 0.0}), _task(), STARTS, 50)
    assert g["max"] == 0.0 and g["steps"] == 150


def test_pursuit_is_gentle_and_a_switching_network_is_steep():
    task = _task()
    gentle = local_gain(PursuitController({0: (3.0, 0.0)}), task, STARTS, 80)
    assert gentle["p90"] < 2.0
    net = BatchedMLP(1, 4 + task.ldba.n_states + task.ldba.n_acc, 2, (8,), "tanh")
    with torch.no_grad():       # steering = tanh(−20 · sin θ): the car slides along θ = 0
        net.weights[0][0, 3, 0], net.weights[0][0, 3, 1] = 20.0, -20.0
        net.weights[1][0, 0, 1], net.weights[1][0, 1, 1] = -1.0, 1.0
        net.biases[1][0, 0, 0] = 1.0      # speed tanh(1)
    ctrl = PolicyController(net, task.ldba.n_states, task.ldba.n_acc)
    steep = local_gain(ctrl, task, STARTS, 80)
    assert steep["p90"] > 10 * gentle["p90"]
    assert steep["share_above_10"] > 0.2 and gentle["share_above_10"] == 0.0
