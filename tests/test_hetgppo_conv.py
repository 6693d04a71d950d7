"""HetGPPOConv (Eq. 1), the communication graph, make_mlp and StackedMLP."""

from __future__ import annotations

import copy
import inspect

import pytest
import torch
from hetgppo_oracle import hetgppo_loop
from torch import nn
from torch_geometric.nn import MessagePassing

from rllib_cohet.nn import HetGPPOConv, SelfOnlyConv, StackedMLP, make_mlp
from rllib_cohet.nn.comm_graph import build_comm_graph, edge_features

CONV = HetGPPOConv()
CONV_WITH_DISTANCE = HetGPPOConv(edge_distance=True)


def agent_mlps(
    n: int, z_dim: int = 3, edge_dim: int = 4, out_dim: int = 6, hidden: tuple[int, ...] = (8,)
) -> tuple[list[nn.Sequential], list[nn.Sequential]]:
    """Each agent's own psi_i (Z -> H) and phi_i (Z + P + V -> H), float64."""
    psi = [make_mlp(z_dim, hidden, out_dim).double() for _ in range(n)]
    phi = [make_mlp(z_dim + edge_dim, hidden, out_dim).double() for _ in range(n)]
    return psi, phi


def random_case(seed: int, b: int = 5, n: int = 4, edge_distance: bool = False):
    torch.manual_seed(seed)
    psi, phi = agent_mlps(n, edge_dim=5 if edge_distance else 4)
    z = torch.randn(b, n, 3, dtype=torch.float64, requires_grad=True)
    pos = 2 * torch.rand(b, n, 2, dtype=torch.float64)
    vel = torch.randn(b, n, 2, dtype=torch.float64)
    return psi, phi, z, pos, vel


def conv(
    psi_mlps, phi_mlps, z, pos, vel, comm_radius: float, edge_distance: bool = False
) -> torch.Tensor:
    """The batched layer, stacking the agents' own networks for this call."""
    psi, phi = StackedMLP.from_mlps(psi_mlps), StackedMLP.from_mlps(phi_mlps)
    layer = CONV_WITH_DISTANCE if edge_distance else CONV
    return layer(z, pos, vel, comm_radius, psi, phi)


def hand_mlps() -> tuple[list[nn.Sequential], list[nn.Sequential]]:
    """psi_i(z) = a_i z, phi_i(z_j || e) = c_i z_j + dpx + 2 dvx + d_i; a=(1,2,3), c=(10,20,30)."""
    psi, phi = agent_mlps(3, z_dim=1, edge_dim=4, out_dim=1, hidden=())
    psi, phi = [m.float() for m in psi], [m.float() for m in phi]
    with torch.no_grad():
        abcd = zip((1.0, 2.0, 3.0), (10.0, 20.0, 30.0), (0.25, 0.5, 0.75), strict=True)
        for i, (a, c, d) in enumerate(abcd):
            psi[i][0].weight.fill_(a)
            psi[i][0].bias.zero_()
            phi[i][0].weight.copy_(torch.tensor([[c, 1.0, 0.0, 2.0, 0.0]]))
            phi[i][0].bias.fill_(d)
    return psi, phi


def test_eq1_by_hand_with_one_agent_out_of_range():
    z = torch.tensor([[[1.0], [2.0], [3.0]]])
    pos = torch.tensor([[[0.0, 0.0], [1.0, 0.0], [5.0, 0.0]]])  # agent 2 is 4+ away
    vel = torch.tensor([[[0.0, 0.0], [0.5, 0.0], [0.0, 0.0]]])
    h = conv(*hand_mlps(), z, pos, vel, comm_radius=2.0)
    # h0 = 1*1 + (10*2 + (1-0) + 2*(0.5-0) + 0.25); h1 = 2*2 + (20*1 + (0-1) + 2*(0-0.5) + 0.5)
    # h2 = 3*3 (no neighbours). A sender-side phi would give h0 = 43.5; p_i - p_j, h0 = 19.25.
    torch.testing.assert_close(h, torch.tensor([[[23.25], [22.5], [9.0]]]))


def test_eq1_by_hand_with_the_distance_in_e_ij():
    """phi_i(z_j || e) = c_i z_j + dpx + 2 |dp| + 3 dvx + d_i (e = dp || |dp| || dv)."""
    psi, phi = agent_mlps(3, z_dim=1, edge_dim=5, out_dim=1, hidden=())
    with torch.no_grad():
        for i, (a, c, d) in enumerate(((1.0, 10.0, 0.25), (2.0, 20.0, 0.5), (3.0, 30.0, 0.75))):
            psi[i][0].weight.fill_(a)
            psi[i][0].bias.zero_()
            phi[i][0].weight.copy_(torch.tensor([[c, 1.0, 0.0, 2.0, 3.0, 0.0]]))
            phi[i][0].bias.fill_(d)
    z = torch.tensor([[[1.0], [2.0], [3.0]]], dtype=torch.float64)
    pos = torch.tensor([[[0.0, 0.0], [3.0, 4.0], [50.0, 0.0]]], dtype=torch.float64)  # |dp| = 5
    vel = torch.tensor([[[0.0, 0.0], [0.5, 0.0], [0.0, 0.0]]], dtype=torch.float64)
    h = conv(psi, phi, z, pos, vel, 6.0, edge_distance=True)
    # h0 = 1 + (10*2 + 3 + 2*5 + 3*0.5 + 0.25); h1 = 4 + (20*1 - 3 + 2*5 - 3*0.5 + 0.5); h2 = 9
    torch.testing.assert_close(h, torch.tensor([[[35.75], [30.0], [9.0]]], dtype=torch.float64))


def test_edge_features_insert_the_distance_after_the_relative_position():
    p_ij, v_ij = torch.tensor([[3.0, -4.0]]), torch.tensor([[1.0, 2.0]])
    assert edge_features(p_ij, v_ij).tolist() == [[3.0, -4.0, 1.0, 2.0]]
    assert edge_features(p_ij, v_ij, distance=True).tolist() == [[3.0, -4.0, 5.0, 1.0, 2.0]]


@pytest.mark.parametrize("edge_distance", [False, True], ids=["paper_e_ij", "with_distance"])
def test_batched_conv_equals_per_agent_loop(edge_distance):
    psi, phi, z, pos, vel = random_case(0, edge_distance=edge_distance)
    n_edges = build_comm_graph(pos, vel, 1.0).edge_index.shape[1]
    assert 0 < n_edges < 5 * 4 * 3, "the case must have edges both in and out of range"
    torch.testing.assert_close(conv(psi, phi, z, pos, vel, 1.0, edge_distance),
                               hetgppo_loop(psi, phi, z, pos, vel, 1.0, edge_distance))


@pytest.mark.parametrize("edge_distance", [False, True], ids=["paper_e_ij", "with_distance"])
def test_batched_conv_gives_each_agent_the_oracle_parameter_gradients(edge_distance):
    psi, phi, z, pos, vel = random_case(8, edge_distance=edge_distance)
    psi_ref, phi_ref = copy.deepcopy(psi), copy.deepcopy(phi)
    weights = torch.randn(5, 4, 6, dtype=torch.float64)
    (conv(psi, phi, z, pos, vel, 1.0, edge_distance) * weights).sum().backward()
    (hetgppo_loop(psi_ref, phi_ref, z, pos, vel, 1.0, edge_distance) * weights).sum().backward()
    for mine, ref in zip(psi + phi, psi_ref + phi_ref, strict=True):
        for p, q in zip(mine.parameters(), ref.parameters(), strict=True):
            assert p.grad is not None and p.grad.abs().sum() > 0
            torch.testing.assert_close(p.grad, q.grad)


def test_no_edges_gives_psi_only():
    psi, phi, z, pos, vel = random_case(1)
    torch.testing.assert_close(conv(psi, phi, z, pos, vel, 0.0), StackedMLP.from_mlps(psi)(z))


def test_self_only_conv_is_psi_whatever_the_neighbours():
    psi, phi, z, pos, vel = random_case(2)
    stacked = StackedMLP.from_mlps(psi)
    layer = SelfOnlyConv()
    assert list(layer.parameters()) == []
    torch.testing.assert_close(layer(z, pos, vel, 10.0, stacked), stacked(z))
    torch.testing.assert_close(layer(z, pos, vel, 10.0, stacked), conv(psi, phi, z, pos, vel, 0.0))
    with pytest.raises(ValueError, match=r"z \(5, 4\)"):
        layer(z[:, :, 0], pos, vel, 1.0, stacked)


@pytest.mark.parametrize("edge_distance", [False, True], ids=["paper_e_ij", "with_distance"])
def test_translation_invariance(edge_distance):
    psi, phi, z, pos, vel = random_case(3, edge_distance=edge_distance)
    shift = torch.tensor([3.7, -1.2], dtype=torch.float64)
    torch.testing.assert_close(conv(psi, phi, z, pos + shift, vel, 1.0, edge_distance),
                               conv(psi, phi, z, pos, vel, 1.0, edge_distance))


def test_agent_moving_out_of_range_leaves_psi_plus_remaining_neighbours():
    psi, phi, z, _, vel = random_case(4, b=1, n=3)
    pos = torch.tensor([[[0.0, 0.0], [0.3, 0.0], [0.0, 0.4]]], dtype=torch.float64)
    before = conv(psi, phi, z, pos, vel, 1.0)
    pos[0, 2] = torch.tensor([10.0, 10.0])
    after = conv(psi, phi, z, pos, vel, 1.0)

    def msg(i: int, j: int) -> torch.Tensor:
        e_ij = torch.cat([pos[0, j] - pos[0, i], vel[0, j] - vel[0, i]])
        return phi[i](torch.cat([z[0, j], e_ij]))

    assert not torch.allclose(before[0, 0], after[0, 0])
    torch.testing.assert_close(after[0, 0], psi[0](z[0, 0]) + msg(0, 1))
    torch.testing.assert_close(after[0, 1], psi[1](z[0, 1]) + msg(1, 0))
    torch.testing.assert_close(after[0, 2], psi[2](z[0, 2]))


def test_gradient_flows_only_from_neighbours():
    psi, phi, z, _, vel = random_case(5, b=1, n=3)
    pos = torch.tensor([[[0.0, 0.0], [0.5, 0.0], [3.0, 0.0]]], dtype=torch.float64)
    (dz,) = torch.autograd.grad(conv(psi, phi, z, pos, vel, 1.0)[0, 0].sum(), z)
    assert dz[0, 1].abs().sum() > 0  # agent 1 is in range of agent 0
    assert torch.equal(dz[0, 2], torch.zeros(3, dtype=torch.float64))  # agent 2 is not


def test_conv_owns_no_parameters_and_pyg_passes_phi_through_to_message():
    layer = HetGPPOConv()
    assert list(layer.parameters()) == [] and list(layer.buffers()) == []
    # PyG compiled its jinja `propagate` (it falls back silently on failure), typed by
    # `propagate_type`; `phi` reaches `message` unchanged on that path and on the original one.
    assert HetGPPOConv.propagate.__module__.startswith("rllib_cohet.nn.hetgppo_conv_HetGPPOConv")
    assert inspect.signature(HetGPPOConv.propagate).parameters["phi"].annotation is StackedMLP
    psi, phi, z, pos, vel = random_case(9)
    want = conv(psi, phi, z, pos, vel, 1.0)
    layer.propagate = HetGPPOConv._orig_propagate.__get__(layer, MessagePassing)
    got = layer(z, pos, vel, 1.0, StackedMLP.from_mlps(psi), StackedMLP.from_mlps(phi))
    torch.testing.assert_close(got, want)


def test_comm_graph_edges_and_attributes():
    pos = torch.tensor([[[0.0, 0.0], [2.0, 0.0], [0.0, 5.0]]] * 2)  # 0-1 exactly at the radius
    vel = torch.arange(12.0).view(2, 3, 2)
    edge_index, e_ij = build_comm_graph(pos, vel, 2.0)
    assert edge_index.tolist() == [[1, 0, 4, 3], [0, 1, 3, 4]]  # source j -> target i, b*n+i
    torch.testing.assert_close(e_ij[0], torch.tensor([2.0, 0.0, 2.0, 2.0]))  # p_1-p_0 || v_1-v_0


def test_make_mlp_layout():
    mlp = make_mlp(4, (5, 7), 2, activation="elu", activate_last=True)
    assert [type(m) for m in mlp] == [nn.Linear, nn.ELU, nn.Linear, nn.ELU, nn.Linear, nn.ELU]
    assert [type(m) for m in make_mlp(4, (), 2)] == [nn.Linear]


def test_stacked_mlp_equals_each_agents_mlp_and_agents_differ():
    torch.manual_seed(6)
    mlps = [make_mlp(4, (5, 7), 2, activation="elu", activate_last=True) for _ in range(3)]
    stacked = StackedMLP.from_mlps(mlps)
    assert (stacked.n_agents, stacked.in_dim, stacked.out_dim) == (3, 4, 2)
    x = torch.randn(6, 3, 4)
    want = torch.stack([mlps[k](x[:, k]) for k in range(3)], dim=1)
    torch.testing.assert_close(stacked(x), want)
    torch.testing.assert_close(stacked(x[None]), want[None])  # any leading dims
    y = stacked(x[:, :1].expand(6, 3, 4))  # the same input for every agent
    assert not torch.allclose(y[:, 0], y[:, 1]) and not torch.allclose(y[:, 1], y[:, 2])


def test_stacked_mlp_gradients_reach_each_agents_own_parameters():
    torch.manual_seed(10)
    mlps = [make_mlp(4, (5,), 2) for _ in range(3)]
    refs = copy.deepcopy(mlps)
    x, c = torch.randn(6, 3, 4), torch.randn(6, 3, 2)
    (StackedMLP.from_mlps(mlps)(x) * c).sum().backward()
    for k in range(3):  # agent k's gradient is that of its own MLP on its own slice
        (refs[k](x[:, k]) * c[:, k]).sum().backward()
        for p, q in zip(mlps[k].parameters(), refs[k].parameters(), strict=True):
            assert p.grad is not None and p.grad.abs().sum() > 0
            torch.testing.assert_close(p.grad, q.grad)
    for m in mlps:
        m.zero_grad(set_to_none=True)
    StackedMLP.from_mlps(mlps)(x)[:, 1].sum().backward()  # a loss on agent 1's outputs only
    for k, m in enumerate(mlps):
        nonzero = [bool(p.grad.abs().sum() > 0) for p in m.parameters()]
        assert nonzero == [k == 1] * len(nonzero)


def test_stacked_mlp_forward_indexed_equals_per_row_mlp():
    torch.manual_seed(7)
    mlps = [make_mlp(3, (5,), 2) for _ in range(4)]
    stacked = StackedMLP.from_mlps(mlps)
    agent_idx = torch.tensor([2, 0, 2, 2, 0, 3, 2])  # agent 1 has no rows
    x = torch.randn(7, 3)
    want = torch.stack([mlps[int(k)](row) for row, k in zip(x, agent_idx, strict=True)])
    torch.testing.assert_close(stacked.forward_indexed(x, agent_idx), want)
    assert stacked.forward_indexed(x[:0], agent_idx[:0]).shape == (0, 2)


def _leaky(slope: float) -> nn.Sequential:
    return nn.Sequential(nn.Linear(4, 5), nn.LeakyReLU(slope), nn.Linear(5, 2))


@pytest.mark.parametrize(
    ("first", "other", "shown"),
    [
        (lambda: make_mlp(4, (5,), 2), lambda: make_mlp(4, (6,), 2), "layer widths"),
        (lambda: make_mlp(4, (5,), 2), lambda: make_mlp(3, (5,), 2), "layer widths"),
        (lambda: make_mlp(4, (5,), 2), lambda: make_mlp(4, (5, 5), 2), "layer widths"),
        (lambda: make_mlp(4, (5,), 2), lambda: make_mlp(4, (5,), 2, "relu"), "activation"),
        (lambda: make_mlp(4, (5,), 2), lambda: make_mlp(4, (5,), 2, activate_last=True),
         "activate_last"),
        (lambda: _leaky(0.1), lambda: _leaky(0.2), "activation"),
        (lambda: make_mlp(4, (5,), 2), lambda: make_mlp(4, (5,), 2).double(), "dtype"),
        (lambda: make_mlp(4, (5,), 2),
         lambda: nn.Sequential(nn.Linear(4, 5), nn.Tanh(), nn.Tanh(), nn.Linear(5, 2)),
         "agent 1.s MLP must be"),
        (lambda: make_mlp(4, (5,), 2),
         lambda: nn.Sequential(nn.Linear(4, 5), nn.Tanh(), nn.Linear(5, 2), nn.ReLU()),
         "must be the same"),
        (lambda: make_mlp(4, (5,), 2),
         lambda: nn.Sequential(nn.Linear(4, 5), nn.Tanh(), nn.Linear(5, 2, bias=False)), "bias"),
    ],
)
def test_from_mlps_rejects_mismatched_mlps(first, other, shown):
    with pytest.raises(ValueError, match=shown):
        StackedMLP.from_mlps([first(), other()])
    StackedMLP.from_mlps([first(), first()])  # while the same structure twice is fine


def test_from_mlps_rejects_no_mlps_and_non_mlps():
    with pytest.raises(ValueError, match="at least one"):
        StackedMLP.from_mlps([])
    with pytest.raises(ValueError, match="nn.Sequential"):
        StackedMLP.from_mlps([nn.Linear(3, 2)])


def test_unknown_activation_lists_valid_ones():
    with pytest.raises(ValueError, match="'tanh'"):
        make_mlp(3, (), 1, activation="sigmoidish")


@pytest.mark.parametrize(
    ("z_shape", "pos_shape", "vel_shape", "mlps", "shown"),
    [
        ((5, 3, 3), (5, 3, 2), (5, 3, 2), (4, 3, 4, 6), r"z \(5, 3, 3\).*psi \(n_agents=4"),
        ((5, 4, 3), (6, 4, 2), (5, 4, 2), (4, 3, 4, 6), r"pos \(6, 4, 2\)"),  # B mismatch
        ((5, 4, 3), (5, 4, 3), (5, 4, 2), (4, 3, 4, 6), r"pos \(5, 4, 3\).*phi.*in_dim=7"),
        ((5, 4, 3), (5, 4, 2), (5, 2), (4, 3, 4, 6), r"vel \(5, 2\)"),  # missing axis
        ((5, 4, 2), (5, 4, 2), (5, 4, 2), (4, 3, 4, 6), r"z \(5, 4, 2\).*psi.*in_dim=3"),
    ],
)
def test_conv_shape_errors_print_shapes(z_shape, pos_shape, vel_shape, mlps, shown):
    n, z_dim, edge_dim, out_dim = mlps
    psi, phi = agent_mlps(n, z_dim, edge_dim, out_dim)
    args = (torch.zeros(z_shape), torch.zeros(pos_shape), torch.zeros(vel_shape), 1.0)
    with pytest.raises(ValueError, match=shown):
        conv([m.float() for m in psi], [m.float() for m in phi], *args)


def test_conv_rejects_psi_phi_output_mismatch():
    psi, _ = agent_mlps(4, out_dim=5)
    _, phi = agent_mlps(4, out_dim=6)
    z, pos, vel = torch.zeros(2, 4, 3), torch.zeros(2, 4, 2), torch.zeros(2, 4, 2)
    with pytest.raises(ValueError, match=r"psi.*out_dim=5.*phi.*out_dim=6"):
        conv(psi, phi, z.double(), pos.double(), vel.double(), 1.0)


def test_stacked_mlp_and_graph_shape_errors_print_shapes():
    stacked = StackedMLP.from_mlps([make_mlp(4, (), 2) for _ in range(3)])
    with pytest.raises(ValueError, match=r"\(2, 3, 5\)"):
        stacked(torch.zeros(2, 3, 5))
    with pytest.raises(ValueError, match=r"agent_idx \(3,\)"):
        stacked.forward_indexed(torch.zeros(2, 4), torch.zeros(3, dtype=torch.long))
    with pytest.raises(ValueError, match=r"\[0, 3\)"):
        stacked.forward_indexed(torch.zeros(1, 4), torch.tensor([3]))
    with pytest.raises(ValueError, match=r"weights \[\(3, 4, 2\)\], biases \[\(3, 3\)\]"):
        StackedMLP([torch.zeros(3, 4, 2)], [torch.zeros(3, 3)], torch.tanh)
    with pytest.raises(ValueError, match=r"pos \(3, 2\)"):
        build_comm_graph(torch.zeros(3, 2), torch.zeros(1, 3, 2), 1.0)
