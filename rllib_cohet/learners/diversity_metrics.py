"""System Neural Diversity logged by the learner every ``diversity.snd_interval`` updates.

:class:`DiversityMetricsMixin` computes SND (:mod:`rllib_cohet.diversity`) on the states of
an update's first minibatch (its rows are a shuffled sample of the iteration's states, every
agent's observation row-aligned), at most ``max_states`` of them, with the module before its
first optimizer step: the policies that sampled the iteration. The swap rule of
:func:`~rllib_cohet.diversity.hetgppo_action_samples` makes the samples. It logs
``diversity/snd`` and the per-pair matrix ``diversity/matrix`` (nested lists) as
``reduce="item"`` learner metrics; :func:`move_diversity_to_top` (an ``on_train_result``
callback) lifts them from ``result["learners"]`` to ``result["diversity"]``.
"""

from __future__ import annotations

from typing import Any

import torch
from ray.rllib.core.columns import Columns
from ray.rllib.core.learner.learner import Learner
from ray.rllib.utils.annotations import override

from rllib_cohet.diversity import hetgppo_action_samples, snd_matrix
from rllib_cohet.rl_modules.hetgppo_multi_rl_module import HetGPPOMultiRLModule
from rllib_cohet.settings import DiversitySettings

#: The result key of the SND metrics.
DIVERSITY = "diversity"


def snd_of_states(module: HetGPPOMultiRLModule, obs: torch.Tensor) -> tuple[float, list]:
    """``(SND, [n, n] matrix as nested lists)`` of ``module``'s agents on ``obs [B, n, S]``."""
    with torch.no_grad():
        matrix = snd_matrix(*hetgppo_action_samples(module, obs))
    n = matrix.shape[0]
    if n < 2:
        return 0.0, matrix.cpu().tolist()
    i, j = torch.triu_indices(n, n, 1)
    return float(matrix[i, j].mean()), matrix.cpu().tolist()


class DiversityMetricsMixin:
    """Mixed in before a PPO learner of a joint HetGPPO/IPPO module (module docstring)."""

    @override(Learner)
    def build(self) -> None:
        super().build()
        #: ``diversity:`` settings (off unless the config carries them).
        self.diversity = DiversitySettings.from_learner_config(self.config)
        self._diversity_updates = 0
        self._diversity_due = False

    @override(Learner)
    def before_gradient_based_update(self, *, timesteps: dict[str, Any]) -> None:
        super().before_gradient_based_update(timesteps=timesteps)
        interval = self.diversity.snd_interval
        self._diversity_due = interval > 0 and self._diversity_updates % interval == 0
        self._diversity_updates += 1

    @override(Learner)
    def compute_losses(self, *, fwd_out: dict[str, Any], batch: dict[str, Any]) -> dict[str, Any]:
        if self._diversity_due:
            self._diversity_due = False
            self._log_diversity(batch)
        return super().compute_losses(fwd_out=fwd_out, batch=batch)

    def _log_diversity(self, batch: dict[str, Any]) -> None:
        module = self.module.unwrapped() if hasattr(self.module, "unwrapped") else self.module
        if not isinstance(module, HetGPPOMultiRLModule):
            return
        obs = torch.stack([batch[aid][Columns.OBS] for aid in module.agent_ids], dim=1)
        snd, matrix = snd_of_states(module, obs[: self.diversity.snd_states])
        self.metrics.log_value((DIVERSITY, "snd"), snd, reduce="item")
        self.metrics.log_value((DIVERSITY, "matrix"), matrix, reduce="item")


def move_diversity_to_top(*, result: dict, **kwargs: Any) -> None:
    """``on_train_result``: ``result["learners"]["diversity"]`` -> ``result["diversity"]``
    (when this iteration computed it; dropped otherwise)."""
    learners = result.get("learners")
    found = learners.pop(DIVERSITY, None) if isinstance(learners, dict) else None
    if isinstance(found, dict) and found.get("snd") is not None:
        result[DIVERSITY] = found


__all__ = ["DiversityMetricsMixin", "move_diversity_to_top", "snd_of_states"]
