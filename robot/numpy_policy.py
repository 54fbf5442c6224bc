"""The Q-network's forward pass in numpy (no torch on the robot), and an export folder loaded."""

from __future__ import annotations

import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from navdoe.atomic import atomic_open
from navdoe.errors import InputError
from robot.metadata import METADATA_FILE, PolicyMetadata

WEIGHTS_FILE = "policy.npz"


class NumpyPolicy:
    """An MLP ``obs -> Q(obs, a)``: Linear-ReLU blocks and a linear head, in float32.

    ``layers`` are ``(weight (out, in), bias (out,))`` pairs, input to output, laid out as
    ``torch.nn.Linear`` stores them.
    """

    def __init__(self, layers: Sequence[tuple[np.ndarray, np.ndarray]]) -> None:
        self.layers = [
            (np.asarray(w, dtype=np.float32), np.asarray(b, dtype=np.float32)) for w, b in layers
        ]
        if not self.layers:
            raise ValueError("a network needs at least one layer")
        for k, (w, b) in enumerate(self.layers):
            n_in = self.layers[k - 1][0].shape[0] if k else w.shape[1]
            if w.ndim != 2 or w.shape[1] != n_in or b.shape != (w.shape[0],):
                raise ValueError(f"layer {k}: weight {w.shape} and bias {b.shape} do not chain")

    @property
    def sizes(self) -> tuple[int, ...]:
        """Widths of every layer, input to output."""
        return (self.layers[0][0].shape[1], *(w.shape[0] for w, _ in self.layers))

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q-values ``(..., n_actions)`` of observations ``(..., obs_dim)``."""
        x = np.asarray(obs, dtype=np.float32)
        last = len(self.layers) - 1
        for k, (w, b) in enumerate(self.layers):
            x = x @ w.T + b
            if k < last:
                x = np.maximum(x, 0)
        return x

    def act(self, obs: np.ndarray) -> np.ndarray:
        """Greedy actions ``argmax_a Q(obs, a)`` (...) of observations (..., obs_dim)."""
        return np.argmax(self.q_values(obs), axis=-1)

    def save(self, path: str | Path) -> None:
        """Write the weights as ``.npz`` (``weight_k``, ``bias_k``) atomically."""
        arrays = {}
        for k, (w, b) in enumerate(self.layers):
            arrays[f"weight_{k}"], arrays[f"bias_{k}"] = w, b
        with atomic_open(path, "wb") as fh:
            np.savez(fh, **arrays)  # type: ignore[arg-type]  # numpy stubs: **arrays meets allow_pickle

    @classmethod
    def load(cls, path: str | Path) -> NumpyPolicy:
        """Read weights written by :meth:`save`."""
        try:
            with np.load(path, allow_pickle=False) as data:
                n = len(data.files) // 2
                layers = [(data[f"weight_{k}"], data[f"bias_{k}"]) for k in range(n)]
            return cls(layers)
        except (OSError, KeyError, ValueError, zipfile.BadZipFile) as err:
            raise InputError(
                path, None, f"policy weights written by `doe robot export` ({err})"
            ) from None


def load_export(folder: str | Path) -> tuple[NumpyPolicy, PolicyMetadata]:
    """The policy and metadata of a ``doe robot export`` folder (numpy only)."""
    folder = Path(folder)
    meta = PolicyMetadata.read(folder / METADATA_FILE)
    policy = NumpyPolicy.load(folder / WEIGHTS_FILE)
    if policy.sizes != meta.layers:
        raise InputError(
            folder / WEIGHTS_FILE,
            None,
            f"a network of layer sizes {list(meta.layers)} "
            f"as {METADATA_FILE} says (got {list(policy.sizes)})",
        )
    return policy, meta
