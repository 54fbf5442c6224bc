"""Checkpoint files: what is saved comes back exactly, arrays as arrays and tensors as tensors."""

import numpy as np
import pytest
import torch

from agent import checkpoint as ckpt
from agent.files import CHECKPOINT_FORMAT, checkpoint_dir, checkpoint_path


def test_a_state_comes_back_exactly(tmp_path):
    g = np.random.default_rng(0)
    state = {
        "replay": {"data": g.random((50, 7), dtype=np.float32), "pos": 3, "size": 50},
        "masks": [g.random(5) < 0.5, (g.integers(0, 9, (2, 3)), np.float64(2.5))],
        "strided": g.random((6, 4))[::2, ::-1],
        "readonly": np.arange(4, dtype=np.int64),
        "weights": torch.arange(6.0).reshape(2, 3),
        "rng": g.bit_generator.state,
        "names": np.array(["a", "b"]),  # no tensor dtype: pickled as it is
    }
    state["readonly"].flags.writeable = False
    ckpt.save_checkpoints([tmp_path], [state], step=10)
    back = ckpt.load_checkpoint(tmp_path, 10)
    assert back["format"] == CHECKPOINT_FORMAT and back["step"] == 10
    for key in ("replay", "masks", "strided", "readonly", "names"):
        _assert_same(back[key], state[key])
    assert isinstance(back["weights"], torch.Tensor) and torch.equal(back["weights"],
                                                                       state["weights"])
    assert back["rng"] == state["rng"]
    # on disk the arrays are tensors, whose bytes torch.save writes as they are (fast)
    raw = torch.load(checkpoint_path(tmp_path, 10), weights_only=False)
    assert isinstance(raw["replay"]["data"][ckpt._ARRAY], torch.Tensor)


def test_another_formats_checkpoints_are_not_resumed(tmp_path):
    """An older navdoe's checkpoint (another name) is not a step to resume from; a file of
    another format under this format's name is refused, not misread."""
    checkpoint_dir(tmp_path).mkdir()
    (checkpoint_dir(tmp_path) / "step-000000000005.pt").write_bytes(b"format 1")
    assert ckpt.common_step([tmp_path]) is None
    ckpt.save_checkpoints([tmp_path], [{}], step=5)
    assert ckpt.common_step([tmp_path]) == 5
    torch.save({"format": 1, "step": 5}, checkpoint_path(tmp_path, 5))
    with pytest.raises(ValueError, match="format 1 is not"):
        ckpt.load_checkpoint(tmp_path, 5)


def _assert_same(a, b):
    assert type(a) is type(b)
    if isinstance(b, dict):
        assert a.keys() == b.keys()
        for k in b:
            _assert_same(a[k], b[k])
    elif isinstance(b, list | tuple):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            _assert_same(x, y)
    elif isinstance(b, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b)
    else:
        assert a == b
