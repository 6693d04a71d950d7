"""Parameter sharing in the learner: each shared agent's loss weighted, the group tied after.

With ``policy.sharing``/``policy.groups`` the joint forward of
:class:`~rllib_cohet.rl_modules.HetGPPOMultiRLModule` runs every agent of a group on its
owner's parameters, so the owner's gradient collects every group member's loss. RLlib sums
the modules' losses; :class:`SharedParametersMixin` weights shared agent ``i``'s PPO loss
``L_i`` (a mean over its rows) by ``1 / |G|``, so the owner's gradient is that of

.. math::
    \\frac{1}{|G|} \\sum_{i \\in G} L_i,

the loss of one module fed all the group's rows (every agent of a joint module has the same
rows, masked alike). After each update it copies the owners' new parameters into the other
agents (:meth:`~rllib_cohet.rl_modules.HetGPPOMultiRLModule.tie_shared_parameters`), so the
weights the EnvRunners, checkpoints and exports get are the group's for every agent. Without
sharing both are no-ops: the update is bitwise the unshared one.
"""

from __future__ import annotations

from typing import Any

from ray.rllib.core.learner.learner import Learner
from ray.rllib.utils.annotations import override

from rllib_cohet.rl_modules.hetgppo_multi_rl_module import HetGPPOMultiRLModule


class SharedParametersMixin:
    """Mixed in before a PPO learner whose module may be a sharing HetGPPOMultiRLModule."""

    def _sharing_module(self) -> HetGPPOMultiRLModule | None:
        module = self.module.unwrapped() if hasattr(self.module, "unwrapped") else self.module
        if isinstance(module, HetGPPOMultiRLModule) and module.shares_parameters:
            return module
        return None

    @override(Learner)
    def compute_losses(self, *, fwd_out: dict[str, Any], batch: dict[str, Any]) -> dict[str, Any]:
        losses = super().compute_losses(fwd_out=fwd_out, batch=batch)
        module = self._sharing_module()
        if module is not None:
            for mid, weight in module.loss_weights().items():
                if mid in losses:
                    losses[mid] = losses[mid] * weight
        return losses

    @override(Learner)
    def after_gradient_based_update(self, *, timesteps: dict[str, Any]) -> None:
        module = self._sharing_module()
        if module is not None:
            module.tie_shared_parameters()
        super().after_gradient_based_update(timesteps=timesteps)


__all__ = ["SharedParametersMixin"]
