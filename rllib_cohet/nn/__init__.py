"""Graph building, the HetGPPO conv layer (Eq. 1) and per-agent (stacked) networks.

:class:`HetGPPOConv` is imported lazily (PEP 562): it needs torch-geometric, which takes
seconds to import, and users of the graph helpers alone (e.g. :mod:`rllib_cohet.intrinsic`)
should not pay for it.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from rllib_cohet.nn.agent_mlp import ACTIVATIONS, StackedMLP, make_mlp
from rllib_cohet.nn.comm_graph import CommGraph, build_comm_graph, neighbour_mask, radius_edges

if TYPE_CHECKING:
    from rllib_cohet.nn.hetgppo_conv import HetGPPOConv

__all__ = [
    "ACTIVATIONS",
    "CommGraph",
    "HetGPPOConv",
    "StackedMLP",
    "build_comm_graph",
    "make_mlp",
    "neighbour_mask",
    "radius_edges",
]


def __getattr__(name: str) -> Any:
    if name == "HetGPPOConv":
        from rllib_cohet.nn.hetgppo_conv import HetGPPOConv

        return HetGPPOConv
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
