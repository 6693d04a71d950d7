"""The faster learner computes the same update: RLlib's optimizer step, the former einsum."""

import copy
import math

import numpy as np
import pytest
import torch
from ray.rllib.policy.sample_batch import SampleBatch
from small_learner import SMALL, sampled_learner

from rllib_cohet.learners.aligned_minibatch_iterator import take_rows
from rllib_cohet.learners.fast_torch_learner import surely_finite
from rllib_cohet.nn import StackedMLP, make_mlp
from rllib_cohet.nn.stacked_parameters import StackedParameters
from rllib_cohet.rl_modules.dynamics_module import DYNAMICS_MODULE_ID


def test_surely_finite_finds_every_kind_of_non_finite_entry():
    ok = [torch.zeros(3), torch.full((2, 2), 1e3), torch.tensor(-1.0)]
    assert surely_finite(ok) and surely_finite([])
    for bad in (math.nan, math.inf, -math.inf):
        grads = [*ok, torch.tensor([1.0, bad, 2.0])]
        assert not surely_finite(grads)


def _update(learner, episodes, state, fast: bool) -> dict[str, torch.Tensor]:
    learner.set_state(state)
    learner._fast_update = fast
    np.random.seed(123)  # the aligned iterator's permutations
    torch.manual_seed(123)
    learner.update(episodes=copy.deepcopy(episodes), num_epochs=SMALL["num_epochs"],
                   minibatch_size=SMALL["minibatch_size"], shuffle_batch_per_epoch=True)
    return _parameters(learner)


def _parameters(learner) -> dict[str, torch.Tensor]:
    return {f"{mid}/{k}": v.detach().clone() for mid, m in learner.module.items()
            for k, v in m.named_parameters()}


@pytest.mark.parametrize("variant", ["cohet_team", "ippo_mlp"])
def test_fast_update_equals_rllibs_update(ray_session, variant):
    algo, learner, episodes = sampled_learner(variant)
    state = copy.deepcopy(learner.get_state())
    before = _parameters(learner)
    reference = _update(learner, episodes, state, fast=False)
    assert all(not g["fused"] for o in learner._named_optimizers.values()
               for g in o.param_groups)  # the reference ran Adam's single-tensor path
    fast = _update(learner, episodes, state, fast=True)
    assert all(g["fused"] for o in learner._named_optimizers.values() for g in o.param_groups)
    algo.stop()
    assert reference.keys() == fast.keys() == before.keys()
    moved = [k for k in before if not torch.equal(before[k], reference[k])]
    assert len(moved) == len(before), sorted(set(before) - set(moved))  # all were trained
    if variant == "cohet_team":
        assert any(k.startswith(DYNAMICS_MODULE_ID) for k in moved)
    for k in before:
        torch.testing.assert_close(fast[k], reference[k], rtol=0, atol=1e-5, msg=k)


@pytest.mark.parametrize("variant", ["cohet_team", "ippo"])
def test_shared_stacks_give_bitwise_the_update_of_torch_stack(ray_session, monkeypatch, variant):
    """The whole update (all agents, the dynamics models) with the agents' parameters as
    rows of one leaf per layer equals, bit for bit, the update stacking them every call."""
    algo, learner, episodes = sampled_learner(variant)
    state = copy.deepcopy(learner.get_state())
    before = _parameters(learner)
    shared = _update(learner, episodes, state, fast=True)
    owners: dict[int, set[str]] = {}  # storage -> modules with a parameter in it
    for mid, m in learner.module.items():
        for p in m.parameters():
            owners.setdefault(p.untyped_storage().data_ptr(), set()).add(mid)
    assert max(map(len, owners.values())) == 3  # the shared path ran: 3 agents, one storage
    monkeypatch.setattr(StackedParameters, "enabled", False)
    reference = _update(learner, episodes, state, fast=True)
    algo.stop()
    assert reference.keys() == shared.keys() == before.keys()
    assert all(not torch.equal(before[k], reference[k]) for k in before)
    unequal = [k for k in before if not torch.equal(shared[k], reference[k])]
    assert not unequal, unequal


def test_stacked_mlp_equals_the_einsum_it_replaced_and_sees_new_weights():
    torch.manual_seed(0)
    mlps = [make_mlp(6, (8,), 3, "tanh", activate_last=True) for _ in range(3)]
    x = torch.randn(5, 7, 3, 6)

    def einsum_reference() -> torch.Tensor:  # the former implementation, plain torch ops
        h = x
        for depth in (0, 2):
            w = torch.stack([m[depth].weight.T for m in mlps])
            b = torch.stack([m[depth].bias for m in mlps])
            h = torch.tanh(torch.einsum("...ki,kio->...ko", h, w) + b)
        return h

    torch.testing.assert_close(StackedMLP.from_mlps(mlps)(x), einsum_reference())
    with torch.no_grad():  # the structure check is cached; the weights are read every call
        mlps[1][0].weight.mul_(2.0)
    torch.testing.assert_close(StackedMLP.from_mlps(mlps)(x), einsum_reference())


def test_take_rows_gathers_tensor_and_array_columns_in_order():
    batch = SampleBatch({"t": torch.arange(10.0).view(5, 2), "a": np.arange(5) * 10})
    rows = np.array([4, 0, 2])
    out = take_rows(batch, rows)
    assert torch.equal(out["t"], torch.tensor([[8.0, 9.0], [0.0, 1.0], [4.0, 5.0]]))
    assert out["a"].tolist() == [40, 0, 20]


def _adam_pair(seed: int):
    torch.manual_seed(seed)
    nets = [torch.nn.Linear(4, 3), torch.nn.Linear(4, 2), torch.nn.Linear(2, 2)]
    optims = [torch.optim.Adam(n.parameters(), lr=lr, fused=True)
              for n, lr in zip(nets, (1e-3, 1e-3, 3e-4), strict=True)]
    return nets, optims


def test_fused_adam_step_is_bitwise_each_optimizers_own_step(monkeypatch):
    """Equal settings share one functional-adam call (the first step, which makes the state,
    is each optimizer's own); the parameters and state are bitwise those of optim.step()."""
    import rllib_cohet.learners.fast_torch_learner as fast

    calls = []
    real_adam = fast.adam
    monkeypatch.setattr(fast, "adam", lambda *a, **k: calls.append(len(a[0])) or real_adam(*a, **k))
    (nets, optims), (ref_nets, ref_optims) = _adam_pair(0), _adam_pair(0)
    x = torch.randn(5, 4)
    for step in range(4):
        for group in (nets, ref_nets):
            for net in group:
                net.zero_grad()
                net(x[:, : net.in_features]).pow(2).sum().mul(step + 1).backward()
        fast.fused_adam_step(optims)
        for o in ref_optims:
            o.step()
    assert calls == [4, 2] * 3  # steps 2-4: lr 1e-3 (2 nets x weight, bias), lr 3e-4 (1 net)
    for net, ref in zip(nets, ref_nets, strict=True):
        for p, q in zip(net.parameters(), ref.parameters(), strict=True):
            assert torch.equal(p, q) and not torch.equal(p, torch.zeros_like(p))
    for o, r in zip(optims, ref_optims, strict=True):
        for p, q in zip(o.param_groups[0]["params"], r.param_groups[0]["params"], strict=True):
            assert torch.equal(o.state[p]["step"], r.state[q]["step"])
            assert torch.equal(o.state[p]["exp_avg_sq"], r.state[q]["exp_avg_sq"])


def test_fused_adam_step_leaves_hooked_or_other_optimizers_to_their_own_step(monkeypatch):
    import rllib_cohet.learners.fast_torch_learner as fast

    calls = []
    monkeypatch.setattr(fast, "adam", lambda *a, **k: calls.append(a))
    torch.manual_seed(0)
    a, b = torch.nn.Linear(2, 2), torch.nn.Linear(2, 2)
    hooked = torch.optim.Adam(a.parameters(), fused=True)
    sgd = torch.optim.SGD(b.parameters(), lr=0.1)
    seen = []
    hooked.register_step_post_hook(lambda *_: seen.append("hook"))
    for _ in range(2):
        for net in (a, b):
            net.zero_grad()
            net(torch.ones(1, 2)).sum().backward()
        before = b.weight.detach().clone()
        fast.fused_adam_step([hooked, sgd])
        assert torch.equal(b.weight, before - 0.1 * b.weight.grad)
    assert seen == ["hook", "hook"] and calls == []
