"""Suite-wide settings."""

import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def one_torch_thread():
    """One thread, as every training and evaluation process runs (agent.train, agent.evaluate):
    with more, MKL may split a pack's batched products across threads otherwise than one
    agent's, and the tests of bit-identical packs would compare different roundings."""
    torch.set_num_threads(1)
