"""Seeds for every random stream of a run, derived from the run's one seed."""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Stream(IntEnum):
    """The independent random streams of one run."""

    NETWORK = 0  # initial weights (torch.Generator)
    AGENT = 1  # epsilon-greedy draws and replay sampling (numpy Generator)
    TRAIN_ENV = 2  # the training worlds
    EVAL_ENV = 3  # evaluation repeat r uses (EVAL_ENV, r)
    ROLLOUT = 4  # drawn episode k uses (ROLLOUT, k)
    PROBE_ENV = 5  # probe evaluations (agent.evaluate.evaluate_probes)


def derive_seed(seed: int, stream: IntEnum, *index: int) -> int:
    """A 32-bit seed for ``stream`` (and ``index``) of the run seeded with ``seed`` (a
    :class:`Stream`, or another component's stream enum such as a study's)."""
    ss = np.random.SeedSequence(seed, spawn_key=(int(stream), *index))
    return int(ss.generate_state(1)[0])


def agent_rng(seed: int) -> np.random.Generator:
    """The numpy Generator of a run's agent stream."""
    return np.random.default_rng(derive_seed(seed, Stream.AGENT))
