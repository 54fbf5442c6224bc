"""Double-DQN target, epsilon schedule and the packed update against torch's own tools."""

import copy

import numpy as np
import pytest
import torch
import torch.nn.functional as F

from agent.config import DQNConfig
from agent.dqn import PackedDQN, epsilon_greedy, linear_epsilon, td_target
from agent.network import QNetwork


def test_double_dqn_target_on_a_hand_built_batch():
    reward = torch.tensor([1.0, 2.0, -1.0])
    done = torch.tensor([0.0, 0.0, 1.0])
    next_online = torch.tensor([[1.0, 3.0], [5.0, 0.0], [0.0, 9.0]])
    next_target = torch.tensor([[10.0, 20.0], [30.0, 40.0], [7.0, 8.0]])
    # double: online picks actions [1, 0, 1] -> target values [20, 30, (done)]
    torch.testing.assert_close(
        td_target(reward, done, 0.9, next_online, next_target, double=True),
        torch.tensor([1 + 0.9 * 20, 2 + 0.9 * 30, -1.0]),
    )
    # plain DQN: max of the target network [20, 40, (done)]
    torch.testing.assert_close(
        td_target(reward, done, 0.9, next_online, next_target, double=False),
        torch.tensor([1 + 0.9 * 20, 2 + 0.9 * 40, -1.0]),
    )


def test_linear_epsilon_schedule():
    assert linear_epsilon(0, 1.0, 0.05, 100) == 1.0
    assert linear_epsilon(50, 1.0, 0.05, 100) == pytest.approx(0.525)
    assert linear_epsilon(100, 1.0, 0.05, 100) == pytest.approx(0.05)
    assert linear_epsilon(10_000, 1.0, 0.05, 100) == pytest.approx(0.05)


def test_epsilon_greedy_explores_at_rate_epsilon_and_draws_alike():
    greedy = np.zeros(20_000, np.int64)
    rng = np.random.default_rng(0)
    acts = epsilon_greedy(greedy, 0.3, 5, rng)
    # a random action equals the greedy one 1/5 of the time: P(action != 0) = 0.3 * 4/5
    assert np.mean(acts != 0) == pytest.approx(0.24, abs=0.01)
    np.testing.assert_array_equal(epsilon_greedy(greedy, 0.0, 5, np.random.default_rng(0)), greedy)
    r1, r2 = np.random.default_rng(1), np.random.default_rng(1)
    epsilon_greedy(greedy, 0.0, 5, r1)
    epsilon_greedy(greedy, 1.0, 5, r2)
    assert r1.random() == r2.random()


def _batch(A, B, D, seed):
    g = np.random.default_rng(seed)
    return {
        "obs": g.normal(size=(A, B, D)).astype(np.float32),
        "next_obs": g.normal(size=(A, B, D)).astype(np.float32),
        "action": g.integers(0, 3, (A, B)),
        "reward": (g.normal(size=(A, B)) * 50).astype(np.float32),
        "done": (g.random((A, B)) < 0.2).astype(np.float32),
    }


def test_packed_update_matches_torch_reference_per_agent():
    cfg = DQNConfig(hidden=[8], lr=1e-2, max_grad_norm=0.5, tau=0.1, gamma=0.9)
    learner = PackedDQN(4, 3, cfg, seeds=[0, 1])
    refs = []
    for i in range(2):
        net = QNetwork(4, 3, [8])
        net.load_state_dict(learner.online.agent_state_dict(i))
        refs.append((net, copy.deepcopy(net), torch.optim.Adam(net.parameters(), lr=1e-2)))
    for it in range(3):
        batch = _batch(2, 16, 4, it)
        losses, mean_q = learner.update(batch)
        for i, (net, tgt, opt) in enumerate(refs):
            b = {k: torch.from_numpy(v[i]) for k, v in batch.items()}
            with torch.no_grad():
                best = net(b["next_obs"]).argmax(-1, keepdim=True)
                y = b["reward"] + 0.9 * (1 - b["done"]) * tgt(b["next_obs"]).gather(
                    -1, best
                ).squeeze(-1)
            q = net(b["obs"]).gather(-1, b["action"].unsqueeze(-1)).squeeze(-1)
            assert mean_q[i] == pytest.approx(q.mean().item(), rel=1e-5)
            loss = F.smooth_l1_loss(q, y)
            opt.zero_grad()
            loss.backward()
            torch.nn.utils.clip_grad_norm_(net.parameters(), 0.5)
            opt.step()
            with torch.no_grad():
                for t, o in zip(tgt.parameters(), net.parameters()):
                    t.mul_(0.9).add_(0.1 * o)
            assert losses[i] == pytest.approx(loss.item(), rel=1e-5)
    for i, (net, tgt, _) in enumerate(refs):
        for k, v in learner.online.agent_state_dict(i).items():
            torch.testing.assert_close(v, net.state_dict()[k], rtol=1e-5, atol=1e-6)
        for k, v in learner.target.agent_state_dict(i).items():
            torch.testing.assert_close(v, tgt.state_dict()[k], rtol=1e-5, atol=1e-6)


def test_packed_update_is_bit_identical_to_alone():
    cfg = DQNConfig(hidden=[16, 16])
    pack = PackedDQN(5, 3, cfg, seeds=[10, 11, 12])
    alone = PackedDQN(5, 3, cfg, seeds=[11])
    for it in range(4):
        batch = _batch(3, 32, 5, it)
        pack.update(batch)
        alone.update({k: v[1:2] for k, v in batch.items()})
    for a, p in zip(
        alone.online.agent_state_dict(0).values(), pack.online.agent_state_dict(1).values()
    ):
        assert torch.equal(a, p)
    for a, p in zip(
        alone.agent_state(0)["adam_exp_avg_sq"], pack.agent_state(1)["adam_exp_avg_sq"]
    ):
        assert torch.equal(a, p)


def test_agent_state_round_trip_continues_identically():
    cfg = DQNConfig(hidden=[8], tau=1.0, target_every=2)
    a = PackedDQN(4, 3, cfg, seeds=[0, 1])
    for it in range(3):
        a.update(_batch(2, 8, 4, it))
    b = PackedDQN(4, 3, cfg, seeds=[5, 6])
    b.load_agent_states([a.agent_state(0), a.agent_state(1)])
    for learner in (a, b):
        for it in range(3, 6):
            learner.update(_batch(2, 8, 4, it))
    for p, q in zip(a.online.parameters(), b.online.parameters()):
        assert torch.equal(p, q)
    for p, q in zip(a.target.parameters(), b.target.parameters()):
        assert torch.equal(p, q)


def test_hard_target_update_every_k_updates():
    learner = PackedDQN(4, 3, DQNConfig(hidden=[8], tau=1.0, target_every=2), seeds=[0])
    start = [t.clone() for t in learner.target.parameters()]
    learner.update(_batch(1, 8, 4, 0))
    assert all(torch.equal(t, s) for t, s in zip(learner.target.parameters(), start))
    learner.update(_batch(1, 8, 4, 1))
    assert all(
        torch.equal(t, o) for t, o in zip(learner.target.parameters(), learner.online.parameters())
    )
