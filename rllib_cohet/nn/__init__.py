"""Graph building, the HetGPPO conv layer (Eq. 1) and per-agent (stacked) networks.

:class:`HetGPPOConv` is imported lazily (PEP 562): it needs torch-geometric, which takes
seconds to import, and users of the graph helpers alone (e.g. :mod:`rllib_cohet.intrinsic`)
should not pay for it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rllib_cohet.nn.agent_mlp import ACTIVATIONS, StackedMLP, make_mlp
from rllib_cohet.nn.comm_graph import (
    CommGraph,
    build_comm_graph,
    edge_dim,
    edge_features,
    neighbour_mask,
    radius_edges,
)

if TYPE_CHECKING:
    from rllib_cohet.nn.hetgppo_conv import HetGPPOConv, SelfOnlyConv

__all__ = [
    "ACTIVATIONS",
    "CommGraph",
    "HetGPPOConv",
    "SelfOnlyConv",
    "StackedMLP",
    "build_comm_graph",
    "edge_dim",
    "edge_features",
    "make_mlp",
    "neighbour_mask",
    "radius_edges",
]


def __getattr__(name: str) -> Any:
    if name in ("HetGPPOConv", "SelfOnlyConv"):
        from rllib_cohet.nn import hetgppo_conv

        return getattr(hetgppo_conv, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
