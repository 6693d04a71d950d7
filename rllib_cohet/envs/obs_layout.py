"""The named layout of an agent's observation vector.

Every agent's observation, as RLlib sees it, is the scenario's own observation followed by
the agent's *noise-free* absolute position and velocity read from the simulator state
(``agent.state.pos`` / ``agent.state.vel``)::

    obs = [ o (the scenario's observation, D values) | p (P=2) | v (V=2) ]

so positions and velocities travel with every observation through RLlib's episodes and
connectors (including the next observation at t+1 and PPO's bootstrap step) without any
side channel. Model and reward code never slice raw indices: they call :class:`ObsLayout`.

The scenario's own observation also starts with the (possibly noisy) absolute position and
velocity in all six paper scenarios (``o[..., 0:4]``); :meth:`ObsLayout.features` removes
them, giving the paper's non-absolute node features x_i = trim(o_i) (Algorithm 1, line 5).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class ObsLayout:
    """Where each named part sits in an agent's observation vector.

    Attributes:
        obs_dim: D, the size of the scenario's own observation ``o``.
        pos_dim: P, the size of the absolute position (2 in VMAS).
        vel_dim: V, the size of the absolute velocity (2 in VMAS).
        abs_start: First index, inside ``o``, of the scenario's own absolute features.
        abs_stop: One past the last index, inside ``o``, of those features.
    """

    obs_dim: int
    pos_dim: int = 2
    vel_dim: int = 2
    abs_start: int = 0
    abs_stop: int = 4

    @property
    def size(self) -> int:
        """Length of the full observation vector: D + P + V."""
        return self.obs_dim + self.pos_dim + self.vel_dim

    @property
    def feature_dim(self) -> int:
        """Length of the non-absolute features x_i."""
        return self.obs_dim - (self.abs_stop - self.abs_start)

    @classmethod
    def from_size(cls, size: int, pos_dim: int = 2, vel_dim: int = 2) -> ObsLayout:
        """The layout of a full observation vector of length ``size``."""
        return cls(obs_dim=size - pos_dim - vel_dim, pos_dim=pos_dim, vel_dim=vel_dim)

    def scenario_obs(self, obs: torch.Tensor) -> torch.Tensor:
        """``[..., size] -> [..., D]``: the scenario's own observation o_i."""
        return obs[..., : self.obs_dim]

    def features(self, obs: torch.Tensor) -> torch.Tensor:
        """``[..., size] -> [..., D - 4]``: non-absolute features x_i (absolute ones trimmed)."""
        o = self.scenario_obs(obs)
        return torch.cat([o[..., : self.abs_start], o[..., self.abs_stop :]], dim=-1)

    def position(self, obs: torch.Tensor) -> torch.Tensor:
        """``[..., size] -> [..., P]``: noise-free absolute position p_i."""
        return obs[..., self.obs_dim : self.obs_dim + self.pos_dim]

    def velocity(self, obs: torch.Tensor) -> torch.Tensor:
        """``[..., size] -> [..., V]``: noise-free absolute velocity v_i."""
        return obs[..., self.obs_dim + self.pos_dim : self.size]
