"""RLlib's action post-processing, as one batched function: sampled action -> env action."""

from __future__ import annotations

import torch


def actions_for_env(
    a: torch.Tensor, low: torch.Tensor, high: torch.Tensor, *, normalize: bool, clip: bool
) -> torch.Tensor:
    """The action the env receives for a sampled action ``a`` (RLlib's semantics).

    ``normalize`` (``config.normalize_actions``): ``a`` is read as lying in [-1, 1] and
    mapped onto ``[low, high]``, then clipped; else ``clip`` (``config.clip_actions``) clips
    it to ``[low, high]``; else ``a`` is passed unchanged.
    """
    low, high = low.to(a), high.to(a)
    if normalize:
        return (low + (a + 1.0) * (high - low) / 2.0).clamp(low, high)
    if clip:
        return a.clamp(low, high)
    return a
