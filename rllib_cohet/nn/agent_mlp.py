"""Per-agent MLPs (one ``nn.Sequential`` each) and a call-time stacked view to run them all at once.

In RLlib every agent is its own RLModule and owns its own parameters: RLlib builds one optimizer
per module from ``module.parameters()``. So no module may own parameters stacked across agents.
Instead each agent owns a plain :func:`make_mlp`, and a joint forward builds a
:class:`StackedMLP` from the agents' MLPs at call time. Its weights are those of
:class:`~rllib_cohet.nn.stacked_parameters.StackedParameters`: the agents' own parameters,
shared as the rows of one leaf per layer, so gradients of anything computed with the stack
reach each agent's own parameters (and cost one gradient per layer, not one per agent).
(``torch.func.stack_module_state`` instead returns new, detached leaves, which is what
vmap-style ensembles want but not what we need.)
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Sequence
from typing import Any

import torch
from torch import nn

from rllib_cohet.nn.stacked_parameters import StackedParameters

ACTIVATIONS: dict[str, type[nn.Module]] = {
    "tanh": nn.Tanh,
    "relu": nn.ReLU,
    "elu": nn.ELU,
    "gelu": nn.GELU,
    "silu": nn.SiLU,
    "leaky_relu": nn.LeakyReLU,
    "identity": nn.Identity,
}


def make_mlp(
    in_dim: int,
    hidden: Sequence[int],
    out_dim: int,
    activation: str = "tanh",
    activate_last: bool = False,
) -> nn.Sequential:
    """One agent's MLP: ``nn.Linear`` layers with an activation module between them.

    Layers use ``nn.Linear``'s default initialisation. The result is ``[..., in_dim] ->
    [..., out_dim]``; :meth:`StackedMLP.from_mlps` runs several of them at once.

    Args:
        in_dim: Input features.
        hidden: Hidden layer widths; ``()`` gives a single linear layer.
        out_dim: Output features.
        activation: Name of the activation, one of :data:`ACTIVATIONS`.
        activate_last: Whether the activation also follows the last layer.

    Raises:
        ValueError: On an unknown ``activation``.
    """
    if activation not in ACTIVATIONS:
        raise ValueError(
            f"unknown activation {activation!r}; valid ones are {sorted(ACTIVATIONS)}"
        )
    dims = [in_dim, *hidden, out_dim]
    layers: list[nn.Module] = []
    for depth, (d_in, d_out) in enumerate(zip(dims, dims[1:], strict=False)):
        layers.append(nn.Linear(d_in, d_out))
        if depth < len(dims) - 2 or activate_last:
            layers.append(ACTIVATIONS[activation]())
    return nn.Sequential(*layers)


def _structure(mlp: nn.Sequential, k: int) -> tuple[list[nn.Linear], nn.Module | None, bool]:
    """Splits a :func:`make_mlp`-shaped Sequential into (linears, activation, activate_last).

    Raises ValueError unless it is ``Linear (act Linear)* [act]`` with one activation type.
    """
    mods = list(mlp) if isinstance(mlp, nn.Sequential) else None
    layout = "".join("L" if isinstance(m, nn.Linear) else "a" for m in mods or [])
    acts = [m for m in mods or [] if not isinstance(m, nn.Linear)]
    n_lin = layout.count("L")
    if n_lin == 0 or layout not in ("La" * (n_lin - 1) + "L", "La" * n_lin):
        raise ValueError(
            f"agent {k}'s MLP must be an nn.Sequential of Linear layers with one activation "
            f"module between consecutive layers (optionally one after the last), got {mlp!r}"
        )
    if any(type(a) is not type(acts[0]) or a.extra_repr() != acts[0].extra_repr() for a in acts):
        raise ValueError(f"all activations of one MLP must be the same; agent {k} has {acts}")
    linears = [m for m in mods if isinstance(m, nn.Linear)]
    if any(lin.bias is None for lin in linears):
        raise ValueError(f"every Linear layer must have a bias; agent {k} has {mlp!r}")
    return linears, (acts[0] if acts else None), layout.endswith("a")


#: Per layer, the (weights, biases) of every agent, stacked.
_Stacks = list[tuple[StackedParameters, StackedParameters]]

#: from_mlps' structure check, done once per tuple of MLPs: ``id``s of the MLPs -> (weak
#: references to them, activation, activate_last, their stacked parameters). A joint forward
#: stacks the same agents' MLPs every call; their layers are fixed once built (changing an
#: MLP's layers after it was first stacked is not supported; its parameters change freely:
#: the stacks share their storage, or stack them again when it was replaced).
_STRUCTURE_CACHE: dict[tuple[int, ...], tuple[tuple[weakref.ref, ...], Any, bool, _Stacks]] = {}


def _checked_structure(mlps: Sequence[nn.Sequential]) -> tuple[Any, bool, _Stacks]:
    """(activation, activate_last, stacked parameters per layer) of MLPs that may be stacked.

    Raises ValueError when they may not (see :meth:`StackedMLP.from_mlps`).
    """
    key = tuple(map(id, mlps))
    hit = _STRUCTURE_CACHE.get(key)
    if hit is not None and all(r() is m for r, m in zip(hit[0], mlps, strict=True)):
        return hit[1], hit[2], hit[3]
    parts = [_structure(m, k) for k, m in enumerate(mlps)]
    lin0, act0, last0 = parts[0]

    def widths(lins: list[nn.Linear]) -> list[tuple[int, int]]:
        return [(lin.in_features, lin.out_features) for lin in lins]

    def describe(k: int) -> str:
        lins, act, last = parts[k]
        return (f"layers {widths(lins)}, "
                f"activation {act!r}, activate_last={last}, "
                f"dtype {lins[0].weight.dtype}, device {lins[0].weight.device}")

    for k, (lins, act, last) in enumerate(parts[1:], start=1):
        differs = [
            name for name, same in [
                ("layer widths", widths(lins) == widths(lin0)),
                ("activation", type(act) is type(act0)
                 and (act is None or act.extra_repr() == act0.extra_repr())),
                ("activate_last", last == last0),
                ("dtype", lins[0].weight.dtype == lin0[0].weight.dtype),
                ("device", lins[0].weight.device == lin0[0].weight.device),
            ] if not same
        ]
        if differs:
            raise ValueError(
                f"MLPs differ in {', '.join(differs)}: agent 0 has {describe(0)}; "
                f"agent {k} has {describe(k)}"
            )
    stacks = [(StackedParameters([lins[d] for lins, _, _ in parts], "weight"),
               StackedParameters([lins[d] for lins, _, _ in parts], "bias"))
              for d in range(len(lin0))]
    if len(_STRUCTURE_CACHE) > 4096:  # MLPs built and dropped over and over (tests)
        _STRUCTURE_CACHE.clear()
    _STRUCTURE_CACHE[key] = (tuple(weakref.ref(m) for m in mlps), act0, last0, stacks)
    return act0, last0, stacks


class StackedMLP:
    """A call-time view of ``n`` agents' MLPs with their parameters stacked on an agent axis.

    Not an ``nn.Module`` and owning no parameters: build it per forward with :meth:`from_mlps`
    from the agents' own MLPs, use it, drop it. Layer ``l`` of agent ``k`` computes
    ``x @ weights[l][k] + biases[l][k]``; all agents run in one batched matmul per layer (as
    TorchRL's MultiAgentMLP does with einsum), never a Python loop over agents.

    Attributes:
        weights: Per layer, ``[n, d_in, d_out]`` (agent ``k``'s ``nn.Linear.weight.T``).
        biases: Per layer, ``[n, d_out]``.
        activation: Module or callable applied between layers (and after the last one when
            ``activate_last``).
        activate_last: Whether the activation follows the last layer.
    """

    def __init__(
        self,
        weights: Sequence[torch.Tensor],
        biases: Sequence[torch.Tensor],
        activation: nn.Module | Callable[[torch.Tensor], torch.Tensor],
        activate_last: bool = False,
    ) -> None:
        w_shapes = [tuple(w.shape) for w in weights]
        b_shapes = [tuple(b.shape) for b in biases]
        ok = bool(weights) and len(weights) == len(biases)
        ok = ok and all(len(s) == 3 for s in w_shapes) and all(len(s) == 2 for s in b_shapes)
        ok = ok and all(w[0] == w_shapes[0][0] and b == (w[0], w[2])
                        for w, b in zip(w_shapes, b_shapes, strict=False))
        ok = ok and all(w[2] == nxt[1] for w, nxt in zip(w_shapes, w_shapes[1:], strict=False))
        if not ok:
            raise ValueError(
                "StackedMLP expects matching layers weights [n, d_in, d_out] and biases "
                f"[n, d_out] that chain d_out -> d_in; got weights {w_shapes}, biases {b_shapes}"
            )
        self.weights, self.biases = list(weights), list(biases)
        self.activation, self.activate_last = activation, activate_last

    @classmethod
    def from_mlps(cls, mlps: Sequence[nn.Sequential],
                  index: torch.Tensor | None = None) -> StackedMLP:
        """Stacks the agents' MLPs (differentiably): agent ``k`` is ``mlps[k]``.

        With ``index`` (parameter sharing), ``mlps`` are the slots of a parameter bank (one
        per group of agents that share parameters) and agent ``k`` runs ``mlps[index[k]]``:
        the stacked parameters are gathered, ``leaf.index_select(0, index)``, so the
        forward stays one batched matmul per layer and the backward sums the gradients of
        a slot's agents into that slot.

        Args:
            mlps: One :func:`make_mlp`-shaped ``nn.Sequential`` per agent (or per slot),
                all with the same layer widths, activation and ``activate_last``.
            index: ``[n]`` integer slot of each agent (on the parameters' device), or
                ``None``: one MLP per agent.

        Returns:
            The stacked view; gradients through it reach each ``mlps[k]``'s parameters.

        Raises:
            ValueError: On no MLPs, or MLPs that differ in structure, widths, activation,
                dtype or device (the message says what differs).
        """
        if len(mlps) == 0:
            raise ValueError("from_mlps needs at least one MLP")
        act0, last0, stacks = _checked_structure(mlps)
        # [n, d_out, d_in] stacked as stored, then viewed as [n, d_in, d_out] (no copy of W.T)
        if index is None:
            weights = [w.leaf().transpose(1, 2) for w, _ in stacks]
            biases = [b.leaf() for _, b in stacks]
        else:
            weights = [w.leaf().index_select(0, index).transpose(1, 2) for w, _ in stacks]
            biases = [b.leaf().index_select(0, index) for _, b in stacks]
        out = cls.__new__(cls)  # the shapes are right by construction: skip __init__'s check
        out.weights, out.biases = weights, biases
        out.activation, out.activate_last = act0 if act0 is not None else nn.Identity(), last0
        return out

    @property
    def n_agents(self) -> int:
        """Number of agents ``n``."""
        return self.weights[0].shape[0]

    @property
    def in_dim(self) -> int:
        """Input features per agent."""
        return self.weights[0].shape[1]

    @property
    def out_dim(self) -> int:
        """Output features per agent."""
        return self.weights[-1].shape[2]

    def _agents_first(self, h: torch.Tensor) -> torch.Tensor:
        """The MLPs on ``h`` ``[n, M, d_in]`` (agent axis first) -> ``[n, M, d_out]``.

        One ``baddbmm`` per layer: ``b_k + h_k @ W_k`` for all agents k at once.
        """
        last = len(self.weights) - 1
        for depth, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = torch.baddbmm(b.unsqueeze(1), h, w)
            if depth < last or self.activate_last:
                h = self.activation(h)
        return h

    def _layers(self, x: torch.Tensor) -> torch.Tensor:
        lead, n = x.shape[:-2], self.n_agents
        h = self._agents_first(x.reshape(-1, n, x.shape[-1]).transpose(0, 1))
        return h.transpose(0, 1).reshape(*lead, n, h.shape[-1])

    def __call__(self, x: torch.Tensor) -> torch.Tensor:
        """Agent ``k``'s input goes through agent ``k``'s MLP.

        Args:
            x: ``[..., n, in_dim]``.

        Returns:
            ``[..., n, out_dim]``.
        """
        if x.dim() < 2 or tuple(x.shape[-2:]) != (self.n_agents, self.in_dim):
            raise ValueError(
                f"StackedMLP expects x of shape [..., n={self.n_agents}, in_dim={self.in_dim}], "
                f"got {tuple(x.shape)}"
            )
        return self._layers(x)

    def forward_indexed(self, x: torch.Tensor, agent_idx: torch.Tensor) -> torch.Tensor:
        """Row ``r`` goes through the MLP of agent ``agent_idx[r]``.

        Rows are scattered, grouped by agent, into a zero-padded ``[n, M, in_dim]`` block
        (``M`` = most rows any one agent has), run with the same matmuls as :meth:`__call__`,
        and gathered back. The cost is ``n * M`` rows, i.e. O(R) when agents have similar row
        counts, instead of O(n * R) for running every agent on every row; memory stays
        O(R * width), unlike gathering a weight matrix per row (O(R * in_dim * out_dim)).

        Args:
            x: ``[R, in_dim]``.
            agent_idx: ``[R]`` integer agent index of each row, in ``[0, n)``.

        Returns:
            ``[R, out_dim]``.
        """
        if x.dim() != 2 or x.shape[1] != self.in_dim or agent_idx.shape != x.shape[:1]:
            raise ValueError(
                f"forward_indexed expects x [R, in_dim={self.in_dim}] and agent_idx [R], "
                f"got x {tuple(x.shape)} and agent_idx {tuple(agent_idx.shape)}"
            )
        counts = torch.bincount(agent_idx, minlength=self.n_agents)
        if counts.numel() != self.n_agents:
            raise ValueError(
                f"agent_idx must lie in [0, {self.n_agents}), got {counts.numel() - 1}"
            )
        order = torch.argsort(agent_idx, stable=True)
        start = torch.cumsum(counts, 0) - counts  # first sorted position of each agent's rows
        rank = torch.empty_like(agent_idx)
        rank[order] = torch.arange(x.shape[0], device=x.device) - start[agent_idx[order]]
        m = int(counts.max()) if x.shape[0] else 0
        padded = x.new_zeros(self.n_agents, m, self.in_dim).index_put((agent_idx, rank), x)
        return self._agents_first(padded)[agent_idx, rank]

    def __repr__(self) -> str:
        widths = [self.in_dim, *(w.shape[2] for w in self.weights)]
        return (f"{self.__class__.__name__}(n_agents={self.n_agents}, widths={widths}, "
                f"activation={self.activation!r}, activate_last={self.activate_last})")
