"""Q-networks: a plain MLP (evaluation, export) and a pack of A MLPs held as batched tensors.

The packed network stores layer k of every agent as one ``(A, in, out)`` weight and one
``(A, 1, out)`` bias and runs all agents with ``torch.baddbmm``; its head has ``HEAD_COLUMNS``
columns, zeros past the actions' (MKL's batched products with 10 columns were 2-5x slower than
with 16 on an AMD EPYC, and every width from 12 up gives the same bits). Agent ``i``'s numbers
never mix with another agent's, so an agent trained alone (A = 1) and inside any pack gets the
same bits.
Its gradient is taken by hand (:meth:`PackedQNetwork.backward`), with the operations autograd
would run, so with its bits, but without autograd's full-size gradient per weight view.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise

import torch
import torch.nn.functional as F
from torch import nn

HEAD_COLUMNS = 16  # the packed head's stored width, a multiple of it (zeros past the actions)


def layer_sizes(obs_dim: int, hidden: Sequence[int], n_actions: int) -> list[int]:
    """Widths of every layer, input to output."""
    return [obs_dim, *hidden, n_actions]


class QNetwork(nn.Module):
    """MLP ``obs -> Q(obs, a)`` for every action ``a``: Linear-ReLU blocks and a linear head."""

    def __init__(self, obs_dim: int, n_actions: int, hidden: Sequence[int] = (64, 64)) -> None:
        super().__init__()
        sizes = layer_sizes(obs_dim, hidden, n_actions)
        layers: list[nn.Module] = []
        for k, (n_in, n_out) in enumerate(pairwise(sizes)):
            layers.append(nn.Linear(n_in, n_out))
            if k < len(sizes) - 2:
                layers.append(nn.ReLU())
        self.net = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Q-values ``(..., n_actions)`` of observations ``(..., obs_dim)``."""
        return self.net(obs)

    @classmethod
    def from_state_dict(cls, state: dict[str, torch.Tensor]) -> QNetwork:
        """Rebuild a network (sizes read from the weights) and load ``state`` into it."""
        weights = [state[k] for k in sorted(state, key=_layer_index) if k.endswith(".weight")]
        hidden = [w.shape[0] for w in weights[:-1]]
        net = cls(weights[0].shape[1], weights[-1].shape[0], hidden)
        net.load_state_dict(state)
        return net


def _layer_index(key: str) -> int:
    return int(key.split(".")[1])


class PackedQNetwork(nn.Module):
    """``A`` independent MLP Q-networks of the same shape, evaluated together.

    All parameters live in one ``(A, P)`` tensor ``flat`` (row ``i``: agent ``i``); layer ``k``'s
    weight ``(A, in, out)`` and bias ``(A, 1, out)`` are views of it, so gradient clipping, Adam
    and target updates are a few whole-tensor operations. The head's ``out`` is ``n_actions``
    rounded up to a multiple of ``head_columns`` (1: unpadded); its extra columns are zeros, get
    zero gradients and so stay zeros under Adam and the target updates. ``forward`` maps
    observations ``(A, B, obs_dim)`` to Q-values ``(A, B, n_actions)``; ``flat`` takes no part in
    autograd: :meth:`activations` and :meth:`backward` give the gradient. Agent ``i`` is
    initialised from ``torch.Generator().manual_seed(seeds[i])`` as ``nn.Linear`` initialises
    (uniform in +-1/sqrt(fan_in)), so its start depends on its seed alone.
    """

    def __init__(
        self,
        obs_dim: int,
        n_actions: int,
        hidden: Sequence[int],
        seeds: Sequence[int],
        head_columns: int = HEAD_COLUMNS,
    ) -> None:
        super().__init__()
        sizes = layer_sizes(obs_dim, hidden, n_actions)
        self.n_actions = n_actions
        head = -(-n_actions // head_columns) * head_columns
        self.shapes = list(pairwise([*sizes[:-1], head]))
        rows = []
        for seed in seeds:
            g = torch.Generator().manual_seed(int(seed))
            parts = []
            for (n_in, n_out), (_, stored) in zip(pairwise(sizes), self.shapes, strict=True):
                bound = n_in**-0.5
                w = (torch.rand(n_out, n_in, generator=g) * 2 - 1) * bound
                b = (torch.rand(n_out, generator=g) * 2 - 1) * bound
                pad = stored - n_out  # the head's zero columns
                parts += [F.pad(w, (0, 0, 0, pad)).T.reshape(-1), F.pad(b, (0, pad))]
            rows.append(torch.cat(parts))
        self.flat = nn.Parameter(torch.stack(rows), requires_grad=False)
        self._layers = self.layers()  # views: every change to flat is in place

    @property
    def num_agents(self) -> int:
        return self.flat.shape[0]

    def layers(self, flat: torch.Tensor | None = None) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """``(weight (A, in, out), bias (A, 1, out))`` views of ``flat`` (default: the weights)."""
        flat = self.flat if flat is None else flat
        out, offset = [], 0
        for n_in, n_out in self.shapes:
            w = flat[:, offset : offset + n_in * n_out].view(-1, n_in, n_out)
            offset += n_in * n_out
            b = flat[:, offset : offset + n_out].view(-1, 1, n_out)
            offset += n_out
            out.append((w, b))
        return out

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Q-values ``(A, B, n_actions)`` of observations ``(A, B, obs_dim)``."""
        return self.activations(obs)[-1][..., : self.n_actions]

    def activations(self, obs: torch.Tensor) -> list[torch.Tensor]:
        """Every layer's input, then the head's output: ``[obs, h_1, ..., Q]`` (what backward
        needs; ``Q`` has the stored head's columns, its first ``n_actions`` the Q-values)."""
        out = [obs]
        for k, (w, b) in enumerate(self._layers):
            x = torch.baddbmm(b, out[-1], w)
            if k < len(self._layers) - 1:
                x.relu_()
            out.append(x)
        return out

    def backward(
        self, activations: Sequence[torch.Tensor], grad_q: torch.Tensor, out: torch.Tensor
    ) -> None:
        """Write into ``out`` ``(A, P)`` the gradient of ``sum(grad_q * Q)`` with respect to
        ``flat``, for ``activations`` of this network and ``grad_q`` ``(A, B, n_actions)``."""
        g, grads = F.pad(grad_q, (0, self.shapes[-1][1] - self.n_actions)), self.layers(out)
        for k in range(len(self._layers) - 1, -1, -1):
            (w, _), (grad_w, grad_b), x = self._layers[k], grads[k], activations[k]
            grad_w.copy_(torch.bmm(x.transpose(1, 2), g))
            grad_b.copy_(g.sum(dim=1, keepdim=True))
            if k > 0:  # through the layer and the ReLU whose output x is
                g = torch.ops.aten.threshold_backward(torch.bmm(g, w.transpose(1, 2)), x, 0)

    def agent_state_dict(self, i: int) -> dict[str, torch.Tensor]:
        """Agent ``i`` as a :class:`QNetwork` state dict (``net.0.weight``, ``net.0.bias``, ...)."""
        out = {}
        for k, (w, b) in enumerate(self._unpadded(self.flat.detach()[i : i + 1])):
            out[f"net.{2 * k}.weight"] = w[0].T.clone()
            out[f"net.{2 * k}.bias"] = b[0, 0].clone()
        return out

    @torch.no_grad()
    def load_agent_state_dict(self, i: int, state: dict[str, torch.Tensor]) -> None:
        """Overwrite agent ``i`` with a :class:`QNetwork` state dict of the same shape."""
        for k, (w, b) in enumerate(self._unpadded(self.flat.data[i : i + 1])):
            w[0].copy_(state[f"net.{2 * k}.weight"].T)
            b[0, 0].copy_(state[f"net.{2 * k}.bias"])

    def _unpadded(self, flat: torch.Tensor) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """:meth:`layers` with the head cut to its ``n_actions`` columns."""
        *body, (w, b) = self.layers(flat)
        return [*body, (w[..., : self.n_actions], b[..., : self.n_actions])]
