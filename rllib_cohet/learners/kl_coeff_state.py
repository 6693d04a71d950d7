"""PPO's adaptive KL coefficients in the learner's state, so a restored run keeps them.

RLlib 2.61's ``PPOLearner`` keeps ``curr_kl_coeffs_per_module`` (each module's beta of PPO's
KL term, multiplied by 1.5 or 0.5 after every update against ``kl_target``) outside
``Learner.get_state``: ``Algorithm.restore`` (and so Tune's and ``rllib train --resume``'s)
recreates them at the config's initial ``kl_coeff``. A run cut off and resumed then differs
from one that was not, whenever ``use_kl_loss`` is on (the reference profile). Measured on
RLlib 2.61: after two iterations the coefficients were 0.45; after ``save`` and ``restore``
into a new algorithm there were none (the next update starts again from 0.2).
:class:`KLCoeffStateMixin` adds them to the state under :data:`COMPONENT_KL_COEFFS`.
"""

from __future__ import annotations

from collections.abc import Collection

from ray.rllib.core.learner.learner import Learner
from ray.rllib.utils.annotations import override
from ray.rllib.utils.typing import StateDict

#: The learner-state key of the KL coefficients: ``{module_id: float}``.
COMPONENT_KL_COEFFS = "curr_kl_coeffs"


class KLCoeffStateMixin:
    """Mixed in before a ``PPOLearner`` subclass: the KL coefficients travel with its state."""

    @override(Learner)
    def get_state(
        self,
        components: str | Collection[str] | None = None,
        *,
        not_components: str | Collection[str] | None = None,
        **kwargs,
    ) -> StateDict:
        state = super().get_state(components, not_components=not_components, **kwargs)
        if self._check_component(COMPONENT_KL_COEFFS, components, not_components):
            state[COMPONENT_KL_COEFFS] = {
                mid: float(coeff) for mid, coeff in self.curr_kl_coeffs_per_module.items()
            }
        return state

    @override(Learner)
    def set_state(self, state: StateDict) -> None:
        super().set_state(state)
        for mid, value in state.get(COMPONENT_KL_COEFFS, {}).items():
            # Filled in place: the loss holds these tensors (the dict makes missing ones).
            self.curr_kl_coeffs_per_module[mid].data.fill_(value)
