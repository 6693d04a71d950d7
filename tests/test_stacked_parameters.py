"""StackedParameters: the agents' parameters as rows of one leaf; the same bits as torch.stack."""

import copy

import pytest
import torch

from rllib_cohet.nn import StackedMLP, make_mlp
from rllib_cohet.nn.stacked_parameters import StackedParameters


@pytest.fixture
def reference_stack(monkeypatch):
    """Sets StackedParameters to plain torch.stack (the reference) until the test ends."""
    def off(on: bool = False) -> None:
        monkeypatch.setattr(StackedParameters, "enabled", on)
    return off


def _mlps(n: int, seed: int = 0) -> list[torch.nn.Sequential]:
    torch.manual_seed(seed)
    return [make_mlp(5, (7,), 3, "tanh") for _ in range(n)]


def _train(mlps, x, steps: int) -> list[torch.Tensor]:
    """``steps`` fused-Adam steps on a loss of every agent's output; the last step's grads."""
    optims = [torch.optim.Adam(m.parameters(), lr=1e-2, fused=True) for m in mlps]
    for step in range(steps):
        for o in optims:
            o.zero_grad(set_to_none=True)
        y = StackedMLP.from_mlps(mlps)(x)
        (y.pow(2).sum() * (step + 1) + y[..., 0, :].sum()).backward()
        for o in optims:
            o.step()
    return [p.grad.clone() for m in mlps for p in m.parameters()]


def _flat(mlps) -> list[torch.Tensor]:
    return [p.detach().clone() for m in mlps for p in m.parameters()]


@pytest.mark.parametrize("n", [1, 3])
def test_updates_are_bitwise_those_of_torch_stack(reference_stack, n):
    shared, reference = _mlps(n), _mlps(n)
    x = torch.randn(11, n, 5)
    grads = _train(shared, x, steps=3)
    reference_stack()
    ref_grads = _train(reference, x, steps=3)
    assert all(torch.equal(g, r) for g, r in zip(grads, ref_grads, strict=True))
    assert all(torch.equal(p, q) for p, q in zip(_flat(shared), _flat(reference), strict=True))
    assert not torch.equal(_flat(shared)[0], _flat(_mlps(n))[0])  # it trained


def test_parameters_share_one_storage_and_stay_each_agents_own():
    mlps = _mlps(3)
    objects = [p for m in mlps for p in m.parameters()]
    leaf = StackedMLP.from_mlps(mlps).biases[0]  # layer 0's biases, [3, 7]
    assert [p for m in mlps for p in m.parameters()] == objects  # same Parameter objects
    for k, m in enumerate(mlps):
        assert m[0].bias.data_ptr() == leaf.data_ptr() + k * 7 * 4
    with torch.no_grad():
        mlps[2][0].bias.fill_(0.5)  # a write into the parameter is a write into the leaf
    assert torch.equal(leaf[2], torch.full((7,), 0.5))
    y = StackedMLP.from_mlps(mlps)(torch.randn(4, 3, 5)).sum()
    y.backward()
    assert leaf.grad is None  # handed out to the agents' own parameters
    assert all(p.grad is not None and p.grad.shape == p.shape for p in objects)


def test_stacked_and_direct_uses_in_one_backward_add_up(reference_stack):
    """Agent 1's MLP called on its own beside the stack: its gradient is the sum of both."""
    def grads(mlps):
        x = torch.linspace(-1, 1, 30).view(2, 3, 5)
        loss = StackedMLP.from_mlps(mlps)(x).sum() + 3 * mlps[1](x[:, 1]).pow(2).sum()
        loss.backward()
        return [p.grad.clone() for m in mlps for p in m.parameters()]

    shared = grads(_mlps(3))
    reference_stack()
    assert all(torch.equal(g, r) for g, r in zip(shared, grads(_mlps(3)), strict=True))


def test_gradients_accumulate_over_two_backwards_like_autograd(reference_stack):
    def grads(mlps):
        for scale in (1.0, -2.5):
            (scale * StackedMLP.from_mlps(mlps)(torch.ones(2, 3, 5)).sum()).backward()
        return [p.grad.clone() for m in mlps for p in m.parameters()]

    shared = grads(_mlps(3))
    reference_stack()
    assert all(torch.equal(g, r) for g, r in zip(shared, grads(_mlps(3)), strict=True))


def test_replaced_storage_or_parameter_is_stacked_again():
    mlps = _mlps(3)
    x = torch.randn(4, 3, 5)
    StackedMLP.from_mlps(mlps)(x)
    # new storage (as module.to or load_state_dict(assign=True) make)
    mlps[0][0].weight.data = torch.zeros(7, 5)
    # a new Parameter object
    mlps[2][2].bias = torch.nn.Parameter(torch.full((3,), 4.0))
    stacked = StackedMLP.from_mlps(mlps)
    assert torch.equal(stacked.weights[0][0], torch.zeros(5, 7))
    assert torch.equal(stacked.biases[1][2], torch.full((3,), 4.0))
    stacked(x).sum().backward()
    assert mlps[2][2].bias.grad is not None and mlps[0][0].weight.grad is not None
    assert mlps[2][2].bias.data_ptr() == stacked.biases[1].data_ptr() + 2 * 3 * 4


def test_load_state_dict_writes_through_the_shared_storage():
    mlps, donor = _mlps(2), _mlps(2, seed=7)
    x = torch.randn(4, 2, 5)
    leaf = StackedMLP.from_mlps(mlps).biases[0]
    mlps[1].load_state_dict(donor[1].state_dict())  # RLlib's set_state does this
    assert StackedMLP.from_mlps(mlps).biases[0] is leaf  # still shared, not stacked again
    expect = torch.stack([mlps[0](x[:, 0]), donor[1](x[:, 1])], dim=1)
    torch.testing.assert_close(StackedMLP.from_mlps(mlps)(x), expect, rtol=0, atol=1e-6)


def test_a_frozen_parameter_is_stacked_plainly_and_gets_no_gradient():
    mlps = _mlps(3)
    mlps[1][0].weight.requires_grad_(False)
    StackedMLP.from_mlps(mlps)(torch.randn(4, 3, 5)).sum().backward()
    assert mlps[1][0].weight.grad is None
    assert mlps[0][0].weight.grad is not None and mlps[1][0].bias.grad is not None


def test_inference_mode_makes_no_leaf_and_deep_copies_are_independent():
    mlps = _mlps(2)
    x = torch.randn(4, 2, 5)
    with torch.inference_mode():
        y = StackedMLP.from_mlps(mlps)(x)
    copies = copy.deepcopy(mlps)
    with torch.no_grad():
        copies[0][0].bias.add_(1.0)
    torch.testing.assert_close(StackedMLP.from_mlps(mlps)(x), y.clone(), rtol=0, atol=0)
    assert not torch.equal(StackedMLP.from_mlps(copies)(x), y.clone())
