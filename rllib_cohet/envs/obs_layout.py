"""The named layout of an agent's observation vector.

Every agent's observation, as RLlib sees it, is the scenario's own observation followed by
the agent's *noise-free* absolute position and velocity read from the simulator state
(``agent.state.pos`` / ``agent.state.vel``)::

    obs = [ o (the scenario's observation, D values) | p (P=2) | v (V=2) ]

so positions and velocities travel with every observation through RLlib's episodes and
connectors (including the next observation at t+1 and PPO's bootstrap step) without any
side channel. Model and reward code never slice raw indices: they call :class:`ObsLayout`.

The node features x_i are the paper's non-absolute features x_i = trim(o_i) (Algorithm 1,
line 5). Whether ``o`` starts with the agent's own absolute position and velocity
(``o[..., 0:4] == [p, v]``, as in all six paper scenarios) is a property of the scenario,
checked once when the run is built (:func:`rllib_cohet.envs.scenario_probe.probe_scenario`)
and carried as :attr:`ObsLayout.state_prefix`: where it holds, :meth:`ObsLayout.features`
drops those dims; where it does not, the whole ``o`` is the node features. With
``keep_velocity`` only the position is dropped and the agent's own velocity stays in x_i, as
the CoHet authors' code does (HetGPPO's ``node_velocity`` option).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import torch


@dataclass(frozen=True)
class ObsLayout:
    """Where each named part sits in an agent's observation vector.

    Attributes:
        obs_dim: D, the size of the scenario's own observation ``o``.
        pos_dim: P, the size of the absolute position (2 in VMAS).
        vel_dim: V, the size of the absolute velocity (2 in VMAS).
        state_prefix: Whether ``o`` starts with the agent's own position and velocity
            (``o[..., :P+V]``), which :meth:`features` then drops.
    """

    obs_dim: int
    pos_dim: int = 2
    vel_dim: int = 2
    state_prefix: bool = True

    @property
    def size(self) -> int:
        """Length of the full observation vector: D + P + V."""
        return self.obs_dim + self.pos_dim + self.vel_dim

    @property
    def trimmed(self) -> int:
        """How many leading dims of ``o`` :meth:`features` drops (P + V or 0)."""
        return self.trim()

    def trim(self, keep_velocity: bool = False) -> int:
        """Leading dims of ``o`` dropped from x_i: P + V (P with ``keep_velocity``), or 0."""
        if not self.state_prefix:
            return 0
        return self.pos_dim if keep_velocity else self.pos_dim + self.vel_dim

    @property
    def feature_dim(self) -> int:
        """Length of the non-absolute features x_i."""
        return self.feature_size()

    def feature_size(self, keep_velocity: bool = False) -> int:
        """Length of x_i: ``D - trim(keep_velocity)``."""
        return self.obs_dim - self.trim(keep_velocity)

    @classmethod
    def for_space(cls, fields: dict[str, int], space: Any) -> ObsLayout:
        """The layout given as ``fields`` (the env's, from ``model_config["obs_layout"]``),
        checked against the observation ``space`` it describes.

        Raises:
            ValueError: The space's vector is not ``size`` long.
        """
        layout = cls(**fields)
        if tuple(space.shape) != (layout.size,):
            raise ValueError(f"Observation space of shape {tuple(space.shape)} does not match "
                             f"the env's observation layout {layout} (size {layout.size}).")
        return layout

    def scenario_obs(self, obs: torch.Tensor) -> torch.Tensor:
        """``[..., size] -> [..., D]``: the scenario's own observation o_i."""
        return obs[..., : self.obs_dim]

    def features(self, obs: torch.Tensor, keep_velocity: bool = False) -> torch.Tensor:
        """``[..., size] -> [..., D - trimmed]``: the node features x_i = trim(o_i).

        Args:
            obs: ``[..., size]`` full observations.
            keep_velocity: Drop only the own position, keeping the scenario's own velocity
                in x_i (``[..., D - P]`` where ``state_prefix`` holds).
        """
        return obs[..., self.trim(keep_velocity) : self.obs_dim]

    def position(self, obs: torch.Tensor) -> torch.Tensor:
        """``[..., size] -> [..., P]``: noise-free absolute position p_i."""
        return obs[..., self.obs_dim : self.obs_dim + self.pos_dim]

    def velocity(self, obs: torch.Tensor) -> torch.Tensor:
        """``[..., size] -> [..., V]``: noise-free absolute velocity v_i."""
        return obs[..., self.obs_dim + self.pos_dim : self.size]
