"""Batched multilayer perceptrons: S independent networks (one per seed) evaluated at once.

All parameters of one :class:`BatchedMLP` live in a single flat float32 tensor ``params``;
the weights of layer l are a view of shape (S, in_l, out_l) and its biases a view (S, 1, out_l).
A forward pass is one ``torch.baddbmm`` per layer, and the backward pass (written out by hand,
:meth:`BatchedMLP.backward`) writes the gradients straight into a flat buffer of the same
layout. So an optimiser step, a soft target update or a checkpoint is one tensor operation
whatever the depth, and S seeds cost one Python-level pass instead of S. On a CPU, where a
64 × 400 × 300 product takes a fraction of a millisecond and each interpreted operation a few
microseconds, that overhead is what limits small networks.

Member k computes exactly what ``nn.Sequential(nn.Linear, nn.ReLU, …)`` with weights ``W[k].T``
and biases ``b[k, 0]`` computes (:meth:`BatchedMLP.member`; tested against autograd in
``tests/rl/test_networks.py``).
"""

from __future__ import annotations

from typing import Sequence

import torch
from torch import nn

__all__ = ["BatchedMLP", "dense_forward"]


class BatchedMLP:
    """S independent MLPs ``in_dim → hidden… → out_dim`` with ReLU hidden layers.

    Parameters
    ----------
    n_members : int
        S, the number of independent networks (seeds).
    in_dim, out_dim : int
        Input and output widths.
    hidden : sequence of int
        Hidden widths (the DDPG paper: 400, 300).
    out_activation : "tanh" or None
        ``tanh`` for the actor (actions in [-1, 1]), none for the critic.
    """

    def __init__(self, n_members: int, in_dim: int, out_dim: int, hidden: Sequence[int],
                 out_activation: str | None = None):
        self.n_members = int(n_members)
        self.dims = (int(in_dim), *(int(h) for h in hidden), int(out_dim))
        self.out_activation = out_activation
        self.params = torch.zeros(self.n_params)
        self.weights, self.biases = self.views(self.params)

    @property
    def n_params(self) -> int:
        """Number of scalars over all members."""
        return self.n_members * sum((i + 1) * o for i, o in zip(self.dims[:-1], self.dims[1:]))

    def views(self, flat: torch.Tensor) -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        """Split a flat (n_params,) tensor into per-layer weight (S, in, out) and bias
        (S, 1, out) views (the layout of ``params``; used for gradient buffers too)."""
        weights, biases, off, s = [], [], 0, self.n_members
        for fan_in, fan_out in zip(self.dims[:-1], self.dims[1:]):
            weights.append(flat[off:off + s * fan_in * fan_out].view(s, fan_in, fan_out))
            off += s * fan_in * fan_out
            biases.append(flat[off:off + s * fan_out].view(s, 1, fan_out))
            off += s * fan_out
        return weights, biases

    @torch.no_grad()
    def initialize(self, member: int, generator: torch.Generator, final_init: float) -> None:
        """Draw member ``member``'s weights as Lillicrap et al. (2015, §7) do.

        Hidden layers: weights and biases U(-1/√fan_in, 1/√fan_in); last layer:
        U(-final_init, final_init), so that initial actions and values are near zero.
        """
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            bound = final_init if i == last else w.shape[1] ** -0.5
            w[member].uniform_(-bound, bound, generator=generator)
            b[member].uniform_(-bound, bound, generator=generator)

    def sliced(self, lo: int, hi: int) -> "BatchedMLP":
        """Members lo … hi−1 as a network sharing this one's memory.

        Its per-layer ``weights``/``biases`` are views; it has no flat ``params`` (None).
        DDPG keeps each network and its target in one 2S-member stack this way, so that the
        forward passes of both are single matrix products.
        """
        view = object.__new__(BatchedMLP)
        view.n_members, view.dims = hi - lo, self.dims
        view.out_activation, view.params = self.out_activation, None
        view.weights = [w[lo:hi] for w in self.weights]
        view.biases = [b[lo:hi] for b in self.biases]
        return view

    def tensors(self) -> list[torch.Tensor]:
        """All parameter tensors (weights, then biases), views into shared memory."""
        return [*self.weights, *self.biases]

    def forward(self, x: torch.Tensor, cache: list[torch.Tensor] | None = None
                ) -> torch.Tensor:
        """Evaluate every member on its own inputs.

        Parameters
        ----------
        x : (S, B, in_dim) tensor
            Row block k is fed to member k.
        cache : list, optional
            If given, the input of every layer is appended (needed by :meth:`backward`).

        Returns
        -------
        (S, B, out_dim) tensor
        """
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            if cache is not None:
                cache.append(x)
            x = torch.baddbmm(b, x, w)
            if i < last:
                x = x.relu_()
        if self.out_activation == "tanh":
            x = x.tanh_()
        return x

    __call__ = forward

    def backward(self, cache: list[torch.Tensor], grad: torch.Tensor,
                 grads: "tuple[list[torch.Tensor], list[torch.Tensor]] | None",
                 need_input: bool = False) -> torch.Tensor | None:
        """Backpropagate ``grad`` = ∂L/∂(last layer's pre-activation), shape (S, B, out_dim).

        Writes ∂L/∂params into ``grads`` (``self.views(flat)`` of a flat (n_params,) gradient
        buffer, overwritten) unless it is None, and returns ∂L/∂input (S, B, in_dim) when ``need_input``. The output
        activation is the caller's business (multiply by tanh' first). Only the products
        that are needed are computed: the actor update asks the critic for its input
        gradient only.
        """
        gw, gb = grads if grads is not None else (None, None)
        for i in range(len(self.weights) - 1, -1, -1):
            if gw is not None:
                torch.bmm(cache[i].transpose(1, 2), grad, out=gw[i])
                torch.sum(grad, dim=1, keepdim=True, out=gb[i])
            if i == 0 and not need_input:
                return None
            grad = torch.bmm(grad, self.weights[i].transpose(1, 2))
            if i > 0:
                # ReLU': cache[i] is the ReLU output of layer i-1 (positive ⇔ active).
                grad = torch.ops.aten.threshold_backward(grad, cache[i], 0.0)
        return grad

    def member_float64(self, k: int) -> tuple[tuple[torch.Tensor, ...], tuple[torch.Tensor, ...]]:
        """Member k's weights (in_l, out_l) and biases (out_l,) as float64 copies, the
        network that :func:`dense_forward` evaluates in float64."""
        return (tuple(w[k].detach().double().clone() for w in self.weights),
                tuple(b[k, 0].detach().double().clone() for b in self.biases))

    def member(self, k: int) -> nn.Sequential:
        """Member k as an ordinary ``nn.Sequential`` (a copy; for tests and exports)."""
        layers: list[nn.Module] = []
        last = len(self.weights) - 1
        for i, (w, b) in enumerate(zip(self.weights, self.biases)):
            lin = nn.Linear(w.shape[1], w.shape[2])
            with torch.no_grad():
                lin.weight.copy_(w[k].T)
                lin.bias.copy_(b[k, 0])
            layers.append(lin)
            if i < last:
                layers.append(nn.ReLU())
        if self.out_activation == "tanh":
            layers.append(nn.Tanh())
        return nn.Sequential(*layers)


def dense_forward(x: torch.Tensor, weights: Sequence[torch.Tensor],
                  biases: Sequence[torch.Tensor], out_activation: str | None) -> torch.Tensor:
    """One network on inputs ``x`` (N, in_dim): ``x @ W + b`` per layer, ReLU between
    layers, then the output activation, in the dtype of ``x`` and the weights. The float64
    actor of ``ltlcert.rl.evaluate`` and the float64 network that ``ltlcert.verify``
    certifies both evaluate through this function, so their actions are the same bits."""
    last = len(weights) - 1
    for i, (w, b) in enumerate(zip(weights, biases)):
        x = x @ w + b
        if i < last:
            x = x.relu()
    return x.tanh() if out_activation == "tanh" else x
