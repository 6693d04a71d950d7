"""Learner connector: the GNN outputs h_i that GAE's value estimates need.

RLlib's ``GeneralAdvantageEstimation`` calls ``compute_values`` on each module alone, but a
HetGPPO agent's value ``Gamma_i(h_i)`` depends on its neighbours' messages. This piece,
placed right before GAE, runs the joint forward once over the whole (row-aligned) train
batch, without gradients, and stores each agent's ``h_i`` as its ``Columns.EMBEDDINGS``,
which :meth:`HetGPPOAgentModule.compute_values` reads. With ``critic: separate`` that is the
value trunk's h_i (the policy's trunk is not run here).
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns
from ray.rllib.utils.annotations import override


class AddJointEmbeddings(ConnectorV2):
    """Writes ``batch[agent][Columns.EMBEDDINGS] = h_i`` (the value's) from the joint forward."""

    @override(ConnectorV2)
    def __call__(self, *, rl_module, batch: dict[str, Any], **kwargs) -> Any:
        lengths = {aid: len(batch[aid][Columns.OBS]) for aid in rl_module.agent_ids}
        if len(set(lengths.values())) != 1:
            raise ValueError(f"Agents' train batches are not row-aligned: rows {lengths}.")
        with torch.no_grad():
            h = rl_module.joint_value_embeddings(batch)
        for k, aid in enumerate(rl_module.agent_ids):
            batch[aid][Columns.EMBEDDINGS] = h[:, k]
        return batch
