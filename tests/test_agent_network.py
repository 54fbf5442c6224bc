"""Q-networks: the packed network computes each agent's plain MLP, and an agent's numbers do not
depend on which agents share its pack."""

import torch
from torch import nn

from agent.network import HEAD_COLUMNS, PackedQNetwork, QNetwork


def test_packed_agent_equals_its_plain_mlp():
    packed = PackedQNetwork(6, 4, [16, 8], seeds=[3, 4, 5])
    x = torch.randn(3, 10, 6, generator=torch.Generator().manual_seed(0))
    q = packed(x)
    assert q.shape == (3, 10, 4)
    for i in range(3):
        mlp = QNetwork(6, 4, [16, 8])
        mlp.load_state_dict(packed.agent_state_dict(i))
        torch.testing.assert_close(mlp(x[i]), q[i])


def test_an_agent_starts_from_its_seed_alone():
    alone = PackedQNetwork(6, 4, [16], seeds=[7])
    pack = PackedQNetwork(6, 4, [16], seeds=[1, 7, 9])
    for a, b in zip(alone.parameters(), pack.parameters()):
        assert torch.equal(a[0], b[1])
    x = torch.randn(3, 32, 6)
    assert torch.equal(alone(x[1:2])[0], pack(x)[1])


def test_initialisation_follows_nn_linear_bounds():
    packed = PackedQNetwork(25, 5, [64], seeds=[0])
    (w0, b0), (w1, b1) = packed.layers()
    assert w0.shape == (1, 25, 64) and b1.shape == (1, 1, HEAD_COLUMNS)
    assert w0.abs().max() <= 25**-0.5 and w0.abs().max() > 0.9 * 25**-0.5
    assert b0.abs().max() <= 25**-0.5 and w1.abs().max() <= 64**-0.5 and b1.abs().max() <= 64**-0.5
    # the head's stored columns past the 5 actions are zeros, and its first 5 are nn.Linear's
    assert not w1[..., 5:].any() and not b1[..., 5:].any() and w1[..., :5].abs().min() > 0
    mlp = QNetwork.from_state_dict(packed.agent_state_dict(0))
    assert [m.out_features for m in mlp.net if isinstance(m, nn.Linear)] == [64, 5]


def test_state_dict_round_trip_through_plain_mlp():
    packed = PackedQNetwork(6, 4, [16, 8], seeds=[0, 1])
    mlp = QNetwork(6, 4, [16, 8])
    for p in mlp.parameters():
        nn.init.normal_(p)
    packed.load_agent_state_dict(1, mlp.state_dict())
    sd = packed.agent_state_dict(1)
    assert sd.keys() == mlp.state_dict().keys()
    assert all(torch.equal(sd[k], v) for k, v in mlp.state_dict().items())
    rebuilt = QNetwork.from_state_dict(sd)
    assert [m.out_features for m in rebuilt.net if isinstance(m, nn.Linear)] == [16, 8, 4]
    # agent 0 untouched
    assert torch.equal(
        packed.agent_state_dict(0)["net.0.weight"],
        PackedQNetwork(6, 4, [16, 8], seeds=[0]).agent_state_dict(0)["net.0.weight"],
    )


def test_backward_gives_autograds_gradient():
    """The gradient by hand against torch autograd through the same layers."""
    packed = PackedQNetwork(6, 4, [16, 8], seeds=[0, 1, 2])
    g = torch.Generator().manual_seed(0)
    x = torch.randn(3, 20, 6, generator=g)
    grad_q = torch.randn(3, 20, 4, generator=g)
    out = torch.full_like(packed.flat, float("nan"))  # every element must be written
    packed.backward(packed.activations(x), grad_q, out)

    flat = packed.flat.detach().clone().requires_grad_(True)
    h, layers = x, packed.layers(flat)
    for k, (w, b) in enumerate(layers):
        h = torch.baddbmm(b, h, w)
        h = torch.relu(h) if k < len(layers) - 1 else h
    (h[..., :4] * grad_q).sum().backward()  # the head's 4 actions of its stored columns
    assert flat.grad is not None
    torch.testing.assert_close(out, flat.grad)
    assert not out[:, -(HEAD_COLUMNS - 4) :].any()  # the padding's bias gets no gradient
    # agent 1's gradient depends on agent 1's numbers alone
    alone = PackedQNetwork(6, 4, [16, 8], seeds=[1])
    out1 = torch.empty_like(alone.flat)
    alone.backward(alone.activations(x[1:2]), grad_q[1:2], out1)
    assert torch.equal(out1[0], out[1])
