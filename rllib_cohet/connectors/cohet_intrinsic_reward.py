"""Learner connector: CoHet's intrinsic reward, added to each agent's reward before GAE.

Placed after ``NumpyToTensor`` and before ``GeneralAdvantageEstimation``, so the intrinsic
reward reaches the advantages and value targets (the public reference code adds it after
them, where it never influences training). For every row (sub-env, timestep) it:

1. predicts next observations with the current dynamics models, without gradients
   (Eq. 5; for ``"team"`` only the pairs in N_i^t ∩ N_i^{t+1} that Eq. 6 reads, for
   ``"self"`` each agent's own);
2. computes ``r_int`` with :func:`rllib_cohet.intrinsic.intrinsic_reward` (Eqs. 3-6), using
   the noise-free positions at t and t+1 for the neighbourhoods;
3. adds ``beta * r_int`` to each agent's ``Columns.REWARDS`` (Algorithm 1: r_total =
   r_ext + beta * r_int), except on PPO's artificial bootstrap rows (``LOSS_MASK`` 0);
4. writes the dynamics models' own train batch (inputs o_i^t || a_i^t, targets o_i^{t+1}).

Metrics per agent: ``intrinsic_reward_mean`` (r_int), ``weighted_intrinsic_reward_mean``
(beta * r_int), ``extrinsic_reward_mean`` (r_ext), over the real (non-bootstrap) rows.
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.connectors.connector_v2 import ConnectorV2
from ray.rllib.core.columns import Columns
from ray.rllib.utils.annotations import override

from rllib_cohet.envs.actions import actions_for_env
from rllib_cohet.envs.obs_layout import ObsLayout
from rllib_cohet.intrinsic import intrinsic_reward, neighbour_mask
from rllib_cohet.rl_modules.dynamics_module import DYN_INPUT, DYN_TARGET, DYNAMICS_MODULE_ID


class CoHetIntrinsicReward(ConnectorV2):
    """Adds ``beta * r_int`` to every agent's rewards and feeds the dynamics models.

    Args:
        agent_ids: Agent (= module) ids in agent-axis order.
        beta: Weight of the intrinsic reward, >= 0.
        variant: ``"team"`` (Eq. 6) or ``"self"``.
        error: ``"l2"`` (paper) or ``"mse"`` (reference code).
        comm_radius: Neighbourhood radius for Eqs. 3-6.
        action_low, action_high: Bounds of one agent's action space.
        normalize_actions, clip_actions: RLlib's action post-processing settings, to turn
            the stored (sampled) actions into the actions the env applied.
    """

    def __init__(
        self,
        input_observation_space=None,
        input_action_space=None,
        *,
        agent_ids: list[str],
        beta: float,
        variant: str,
        error: str,
        comm_radius: float,
        action_low,
        action_high,
        normalize_actions: bool,
        clip_actions: bool,
        **kwargs,
    ) -> None:
        super().__init__(input_observation_space, input_action_space, **kwargs)
        self.agent_ids = list(agent_ids)
        self.beta, self.variant, self.error = float(beta), variant, error
        self.comm_radius = float(comm_radius)
        self.action_low = torch.as_tensor(action_low, dtype=torch.float32)
        self.action_high = torch.as_tensor(action_high, dtype=torch.float32)
        self.normalize_actions, self.clip_actions = normalize_actions, clip_actions

    @override(ConnectorV2)
    def __call__(self, *, rl_module, batch: dict[str, Any], metrics=None, **kwargs) -> Any:
        agents = [batch[aid] for aid in self.agent_ids]
        obs = torch.stack([b[Columns.OBS] for b in agents], dim=1)  # [B, n, S]
        next_obs = torch.stack([b[Columns.NEXT_OBS] for b in agents], dim=1)
        a = torch.stack([b[Columns.ACTIONS] for b in agents], dim=1)  # [B, n, A]
        real = agents[0][Columns.LOSS_MASK].bool()  # [B]: False on bootstrap rows
        layout = ObsLayout.from_size(obs.shape[-1])
        a_env = actions_for_env(a.float(), self.action_low, self.action_high,
                                normalize=self.normalize_actions, clip=self.clip_actions)
        x = torch.cat([layout.scenario_obs(obs), a_env], dim=-1)  # o_i^t || a_i^t
        o_next = layout.scenario_obs(next_obs)  # o_i^{t+1}
        dynamics = rl_module[DYNAMICS_MODULE_ID]
        pos, next_pos = layout.position(obs), layout.position(next_obs)
        with torch.no_grad():
            if self.variant == "team":  # Eq. 5, only for the pairs Eq. 6 reads
                n_i = neighbour_mask(pos, self.comm_radius) & neighbour_mask(
                    next_pos, self.comm_radius)  # [b, i, j]: N_i^t ∩ N_i^{t+1}
                predictions = dynamics.predict_pairs(x, n_i.transpose(1, 2))
            else:  # only the diagonal f_i(o_i, a_i) is read by the "self" variant
                own = dynamics.predict_own(x)
                predictions = torch.diag_embed(own.transpose(1, 2)).permute(0, 2, 3, 1)
            r_int = intrinsic_reward(
                o_next, predictions, pos, next_pos,
                comm_radius=self.comm_radius, variant=self.variant, error=self.error,
            )  # Eqs. 3-6, [B, n]
        r_int = torch.where(real.unsqueeze(-1), r_int, torch.zeros_like(r_int))
        n_real = real.sum().clamp_min(1)
        for k, (aid, b) in enumerate(zip(self.agent_ids, agents, strict=True)):
            r_ext = b[Columns.REWARDS]
            if metrics is not None:
                metrics.log_value((aid, "extrinsic_reward_mean"),
                                  float((r_ext * real).sum() / n_real), window=1)
                metrics.log_value((aid, "intrinsic_reward_mean"),
                                  float(r_int[:, k].sum() / n_real), window=1)
                metrics.log_value((aid, "weighted_intrinsic_reward_mean"),
                                  float(self.beta * r_int[:, k].sum() / n_real), window=1)
            b[Columns.REWARDS] = r_ext + (self.beta * r_int[:, k]).to(r_ext.dtype)
        batch[DYNAMICS_MODULE_ID] = {DYN_INPUT: x, DYN_TARGET: o_next, Columns.LOSS_MASK: real}
        return batch
