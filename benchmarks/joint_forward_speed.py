"""Joint forward of the HetGPPO conv: one batched layer vs one conv per agent over the whole graph.

The public HetGPPO code runs every agent's GNN over the whole batched graph and keeps that
agent's rows, n times the compute. Each agent owns its psi/phi (``make_mlp``); they are run:

- ``batched``: ``StackedMLP.from_mlps`` of all agents' psi and phi (done every call, as a joint
  forward must, and included in the time), then :class:`HetGPPOConv` with receiver-indexed
  messages, O(E);
- ``loop``: agent k's own psi/phi in a homogeneous PyG conv over all E edges, for k = 1..n,
  then agent k's rows are kept: O(n * E);
- ``stack``: the two ``StackedMLP.from_mlps`` calls alone (with ``fwd+bwd``, also the backward
  that splits the stacked gradients back into each agent's parameters), i.e. the per-call
  overhead of stacking, also shown as a share of ``batched``.

Usage: ``OMP_NUM_THREADS=1 python benchmarks/joint_forward_speed.py`` (prints a table; CPU).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from functools import partial

import torch
from torch import nn
from torch_geometric.nn import MessagePassing

from rllib_cohet.nn import HetGPPOConv, StackedMLP, make_mlp
from rllib_cohet.nn.comm_graph import build_comm_graph


class SharedConv(MessagePassing):
    """One agent's conv applied to every node: h = psi(z_i) + sum_j phi(z_j || e_ij)."""

    def __init__(self, psi: nn.Module, phi: nn.Module) -> None:
        super().__init__(aggr="add", node_dim=0)
        self.psi, self.phi = psi, phi

    def forward(
        self, z: torch.Tensor, edge_index: torch.Tensor, e_ij: torch.Tensor
    ) -> torch.Tensor:
        return self.psi(z) + self.propagate(edge_index, z=z, e_ij=e_ij, size=(len(z), len(z)))

    def message(self, z_j: torch.Tensor, e_ij: torch.Tensor) -> torch.Tensor:
        return self.phi(torch.cat([z_j, e_ij], dim=-1))


def per_agent_loop(convs: list[SharedConv], z, pos, vel, comm_radius: float) -> torch.Tensor:
    b, n, _ = z.shape
    edge_index, e_ij = build_comm_graph(pos, vel, comm_radius)
    z_flat = z.reshape(b * n, -1)
    return torch.stack([conv(z_flat, edge_index, e_ij).view(b, n, -1)[:, k]
                        for k, conv in enumerate(convs)], dim=1)


def batched(conv: HetGPPOConv, psi: list[nn.Sequential], phi: list[nn.Sequential],
            z, pos, vel, comm_radius: float) -> torch.Tensor:
    return conv(z, pos, vel, comm_radius, StackedMLP.from_mlps(psi), StackedMLP.from_mlps(phi))


def stack_only(psi: list[nn.Sequential], phi: list[nn.Sequential]) -> torch.Tensor:
    """Both stacks; returns a scalar touching every stacked tensor (for the backward)."""
    stacked = (StackedMLP.from_mlps(psi), StackedMLP.from_mlps(phi))
    return sum(t.sum() for s in stacked for t in (*s.weights, *s.biases))


def seconds(fn: Callable[[], torch.Tensor], backward: bool, repeats: int) -> float:
    def once() -> None:
        out = fn()
        if backward:
            out.square().sum().backward()

    once()  # warm-up
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        once()
        times.append(time.perf_counter() - start)
    return sorted(times)[len(times) // 2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=1024)
    parser.add_argument("--width", type=int, default=64, help="Z = H = hidden width")
    parser.add_argument("--radius", type=float, default=0.75, help="positions are U[-1, 1]^2")
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    w = args.width
    print(f"B={args.batch}, Z=H=hidden={w}, radius={args.radius}, "
          f"torch threads={torch.get_num_threads()}; median seconds of {args.repeats} "
          f"(stack: median of {50 * args.repeats})")
    print(f"{'n':>3} {'edges':>7} {'pass':>8} {'batched':>9} {'loop':>9} "
          f"{'loop/batched':>13} {'stack':>9} {'stack/batched':>14}")
    conv = HetGPPOConv()
    for n in (4, 8, 16):
        torch.manual_seed(0)
        psi = [make_mlp(w, (w,), w) for _ in range(n)]
        phi = [make_mlp(w + 4, (w,), w) for _ in range(n)]
        loop = [SharedConv(psi[k], phi[k]) for k in range(n)]
        z = torch.randn(args.batch, n, w, requires_grad=True)
        pos, vel = 2 * torch.rand(args.batch, n, 2) - 1, torch.randn(args.batch, n, 2)
        r = args.radius
        want = batched(conv, psi, phi, z, pos, vel, r)
        assert torch.allclose(per_agent_loop(loop, z, pos, vel, r), want, atol=1e-5)
        n_edges = build_comm_graph(pos, vel, r).edge_index.shape[1]
        for backward in (False, True):
            with torch.set_grad_enabled(backward):
                t_b = seconds(partial(batched, conv, psi, phi, z, pos, vel, r), backward,
                              args.repeats)
                t_l = seconds(partial(per_agent_loop, loop, z, pos, vel, r), backward,
                              args.repeats)
                t_s = seconds(partial(stack_only, psi, phi), backward, 50 * args.repeats)
            label = "fwd+bwd" if backward else "fwd"
            print(f"{n:>3} {n_edges:>7} {label:>8} {t_b:>9.4f} {t_l:>9.4f} {t_l / t_b:>12.1f}x "
                  f"{t_s * 1e3:>7.3f}ms {100 * t_s / t_b:>13.2f}%")


if __name__ == "__main__":
    main()
