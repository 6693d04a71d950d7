"""The optimizer step of RLlib's TorchLearner, the same update with less overhead per minibatch.

RLlib 2.61's ``TorchLearner.apply_gradients`` checks every gradient tensor with
``torch.isfinite(grad).all()`` (one check and one host sync per tensor), then, per optimizer,
checks them all again before ``optim.step()``; and RLlib's optimizers are ``torch.optim.Adam``
with the defaults, which on CPU is the single-tensor path (a Python loop of about ten small
ops per parameter tensor). HetGPPO has 20 tensors per agent, so one minibatch of 3 agents
costs about 120 checks and 600 small Adam ops. :class:`FastTorchLearnerMixin` computes the
same update with:

- one finiteness check over all gradients: the L2 norm of every gradient in one
  ``torch._foreach_norm`` (NaN or inf whenever the gradient has a NaN or an inf), stacked, one
  ``isfinite().all()``; only when it fails (a non-finite entry, or a norm that overflowed on
  huge finite entries) does RLlib's own per-tensor path run (it zeroes non-finite entries
  and warns), so the outcome is always RLlib's;
- Adam's fused kernel (``fused=True``; torch has it on CPU), set on each ``torch.optim.Adam``
  param group before its step (also after a checkpoint's optimizer state restored the old
  flags). Fused Adam computes Adam's formula in another order of floating-point operations,
  so parameters agree with the single-tensor path to rounding (tests/test_fast_learner.py
  checks 1e-5 after a whole update);
- one fused call for the param groups of every agent that share Adam's settings
  (:func:`fused_adam_step`), instead of one ``optim.step()`` per agent: torch's functional
  ``adam`` on the concatenated lists of the groups' parameters, gradients and state. The
  fused kernel works tensor by tensor, so the result is bitwise that of the per-agent steps.
  An optimizer whose state is not made yet (its first step), that has step hooks, or that is
  not a plain ``torch.optim.Adam`` takes its own ``step()``.

Each agent keeps its own RLModule and its own optimizer, with its own state (RLlib's
structure and checkpoints are unchanged). Learning-rate schedulers of torch and AMP grad
scalers take RLlib's own path.
"""

from __future__ import annotations

import torch
from ray.rllib.algorithms.ppo.torch.ppo_torch_learner import PPOTorchLearner
from ray.rllib.core.learner.torch.torch_learner import TorchLearner
from ray.rllib.utils.annotations import override
from ray.rllib.utils.typing import ParamDict
from torch.optim.adam import adam
from torch.optim.optimizer import _global_optimizer_post_hooks, _global_optimizer_pre_hooks

from rllib_cohet.learners.joint_ppo_loss import JointPPOLossMixin
from rllib_cohet.learners.kl_coeff_state import KLCoeffStateMixin
from rllib_cohet.process_setup import setup_process
from rllib_cohet.rllib_compat import learner_optimizer_names, learner_params, plain_optimizer_step


def surely_finite(grads: list[torch.Tensor]) -> bool:
    """True if every entry of every tensor in ``grads`` is finite (one host sync).

    False on any NaN or inf, and also when a norm overflows (entries near the float limit):
    then the caller must check exactly, per entry.
    """
    if not grads:
        return True
    return bool(torch.stack(torch._foreach_norm(grads)).isfinite().all())


def _steps_alone(optim: torch.optim.Optimizer) -> bool:
    """Whether ``optim`` must take its own ``step()`` (see :func:`fused_adam_step`)."""
    if type(optim) is not torch.optim.Adam or optim._optimizer_step_pre_hooks or (
        optim._optimizer_step_post_hooks or _global_optimizer_pre_hooks
        or _global_optimizer_post_hooks
    ):
        return True
    for group in optim.param_groups:
        if not group["fused"] or group["differentiable"] or group["capturable"] or (
            isinstance(group["lr"], torch.Tensor)
        ):
            return True
        for p in group["params"]:
            if p.grad is not None and ("step" not in optim.state[p] or p.grad.is_sparse
                                       or torch.is_complex(p)):
                return True
    return False


def fused_adam_step(optimizers: list[torch.optim.Optimizer]) -> None:
    """``optim.step()`` for every optimizer in ``optimizers``, in few fused Adam calls.

    The param groups of the fused ``torch.optim.Adam`` s with equal settings (lr, betas, eps,
    weight decay, amsgrad, maximize) are stepped by one call of torch's functional ``adam``
    on their concatenated lists; each parameter's state stays in its own optimizer. Any other
    optimizer (see :func:`_steps_alone`) takes its own ``step()``.
    """
    calls: dict[tuple, dict[str, list[torch.Tensor]]] = {}
    for optim in optimizers:
        if _steps_alone(optim):
            optim.step()
            continue
        for group in optim.param_groups:
            key = (group["lr"], *group["betas"], group["eps"], group["weight_decay"],
                   group["amsgrad"], group["maximize"], group["decoupled_weight_decay"])
            lists = calls.setdefault(key, {k: [] for k in (
                "params", "grads", "exp_avgs", "exp_avg_sqs", "max_exp_avg_sqs", "steps")})
            for p in group["params"]:
                if p.grad is None:
                    continue
                state = optim.state[p]
                lists["params"].append(p)
                lists["grads"].append(p.grad)
                lists["exp_avgs"].append(state["exp_avg"])
                lists["exp_avg_sqs"].append(state["exp_avg_sq"])
                if group["amsgrad"]:
                    lists["max_exp_avg_sqs"].append(state["max_exp_avg_sq"])
                lists["steps"].append(state["step"])
    with torch.no_grad():
        for (lr, beta1, beta2, eps, weight_decay, amsgrad, maximize, decoupled), lists in (
            calls.items()
        ):
            if lists["params"]:
                adam(lists["params"], lists["grads"], lists["exp_avgs"], lists["exp_avg_sqs"],
                     lists["max_exp_avg_sqs"], lists["steps"], foreach=False, fused=True,
                     decoupled_weight_decay=decoupled, amsgrad=amsgrad, beta1=beta1,
                     beta2=beta2, lr=lr, weight_decay=weight_decay, eps=eps,
                     maximize=maximize)


class FastTorchLearnerMixin:
    """Mixed in before a ``TorchLearner`` subclass: RLlib's ``apply_gradients``, cheaper.

    ``_fast_update = False`` (a class or instance attribute; tests only) gives RLlib's own
    ``apply_gradients`` and Adam's default single-tensor path, the reference the fast path is
    tested against.
    """

    _fast_update: bool = True

    @override(TorchLearner)
    def apply_gradients(self, gradients_dict: ParamDict) -> None:
        if not self._fast_update or not plain_optimizer_step(self):
            return super().apply_gradients(gradients_dict)
        grads = [g for g in gradients_dict.values() if g is not None]
        if not self.config.torch_skip_nan_gradients and not surely_finite(grads):
            # RLlib's path: warns, replaces nan/inf by finite numbers, then steps.
            return super().apply_gradients(gradients_dict)
        params = learner_params(self)
        for pid, grad in gradients_dict.items():
            params[pid].grad = grad
        optimizers = []
        for module_id, optimizer_names in learner_optimizer_names(self).items():
            for optimizer_name in optimizer_names:
                optim = self.get_optimizer(module_id, optimizer_name)
                if isinstance(optim, torch.optim.Adam):
                    for group in optim.param_groups:
                        if not group.get("differentiable") and not group.get("capturable"):
                            group["foreach"], group["fused"] = False, True
                optimizers.append(optim)
        fused_adam_step(optimizers)
        return None


class FastPPOTorchLearner(
    KLCoeffStateMixin, FastTorchLearnerMixin, JointPPOLossMixin, PPOTorchLearner
):
    """RLlib's ``PPOTorchLearner`` with :class:`FastTorchLearnerMixin`'s optimizer step and,
    for the agents of a joint module, the loss of
    :class:`~rllib_cohet.learners.joint_ppo_loss.JointPPOLossMixin` (both RLlib's update),
    with RLlib's per-minibatch metrics logged once per update to the same reduced values
    (:class:`~rllib_cohet.learners.per_update_metrics.PerUpdateMetricsMixin`, a base of the
    joint loss); its KL coefficients are part of its state
    (:class:`~rllib_cohet.learners.kl_coeff_state.KLCoeffStateMixin`). Its ``build`` sets up
    the process (:func:`~rllib_cohet.process_setup.setup_process`) before any tensor is made."""

    @override(PPOTorchLearner)
    def build(self) -> None:
        setup_process()
        super().build()
