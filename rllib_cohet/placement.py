"""Where a run's processes go, checked before Ray starts: devices, GPUs and CPUs per trial.

A Tune trial of PPO asks Ray for one placement group (RLlib's
``Algorithm.default_resource_request``): the trial's main process (with the local learner
and the local EnvRunner when ``runner.num_learners`` is 0), one bundle per remote EnvRunner
and one per remote learner. Ray reserves the whole group at once or not at all, so a trial
never holds part of what it needs: a group that fits the machine cannot deadlock, and a
group that does not fit waits for ever (Tune prints "insufficient resources" once a minute).
:func:`check_placement` turns the second case into an :class:`ExperimentError` (exit 2)
before Ray starts, or into one warning line on a cluster (which may autoscale).

``environment.device`` is checked too: a torch device name this machine (or, for the
GPUs, the cluster) has, and GPUs where VMAS runs: Ray hides every GPU from an actor that
asks for none (``CUDA_VISIBLE_DEVICES=''``). See ``docs/gpu.md`` for layouts that fit one GPU.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

from rllib_cohet.settings import ExperimentError, RunSettings


def machine_devices() -> str:
    """What torch sees on this machine, in words (``"cpu only (torch sees no CUDA device)"``)."""
    import torch

    n = torch.cuda.device_count() if torch.cuda.is_available() else 0
    if n == 0:
        return "cpu only (torch sees no CUDA device)"
    return f"cpu and {n} CUDA device(s) cuda:0..cuda:{n - 1}"


def check_device(device: str, key: str = "environment.device", *, local: bool = True) -> None:
    """``device`` is a torch device this machine has, or an error naming ``key``.

    Args:
        device: The device name.
        key: Its setting, for the message.
        local: Whether the run is on this machine (with a cluster, only the name is checked
            here; :func:`check_placement` checks the cluster's GPUs).

    Raises:
        ExperimentError: Not a torch device name, or a CUDA device torch does not see here.
    """
    import torch

    try:
        dev = torch.device(device)
    except (RuntimeError, TypeError, ValueError):
        raise ExperimentError(
            f"{key} {device!r} is not a torch device name (use 'cpu' or 'cuda'); this machine "
            f"has {machine_devices()}") from None
    if dev.type == "cpu":
        return
    if dev.type != "cuda":
        raise ExperimentError(
            f"{key} {device!r}: VMAS runs on 'cpu' or 'cuda' only; this machine has "
            f"{machine_devices()}")
    if not local:
        return
    n = torch.cuda.device_count() if torch.cuda.is_available() else 0
    if n == 0 or (dev.index is not None and dev.index >= n):
        raise ExperimentError(
            f"{key} {device!r} is not available: this machine has {machine_devices()}; use "
            f"--set {key}=cpu")


@dataclass(frozen=True)
class TrialResources:
    """What one trial asks Ray for (its placement group, summed over the bundles)."""

    cpus: float
    gpus: float
    bundles: list[dict[str, float]]

    def describe(self, run: RunSettings) -> str:
        r = run.runner
        parts = ["1 main process"]
        if r.num_env_runners:
            parts.append(f"{r.num_env_runners} EnvRunner(s)")
        if r.num_learners:
            parts.append(f"{r.num_learners} learner(s)")
        return f"{self.cpus:g} CPU(s) and {self.gpus:g} GPU(s) ({' + '.join(parts)})"


def trial_resources(config: Any) -> TrialResources:
    """The resources one Tune trial of ``config`` (a ``PPOConfig``) asks for."""
    from ray.rllib.algorithms.ppo import PPO

    pgf = PPO.default_resource_request(config)
    bundles = [dict(b) for b in pgf.bundles]
    return TrialResources(
        cpus=float(sum(b.get("CPU", 0) for b in bundles)),
        gpus=float(sum(b.get("GPU", 0) for b in bundles)),
        bundles=bundles,
    )


def check_gpu_placement(run: RunSettings) -> None:
    """A VMAS on CUDA must run in a process Ray gives a GPU, or an error naming the fix.

    Also refuses ``runner.num_gpus_per_env_runner`` without remote EnvRunners (it would
    ask for nothing: the local runner shares the main process's GPU).
    """
    r = run.runner
    if r.num_gpus_per_env_runner > 0 and r.num_env_runners == 0:
        raise ExperimentError(
            f"runner.num_gpus_per_env_runner {r.num_gpus_per_env_runner:g} has no effect with "
            "runner.num_env_runners 0 (the local runner uses the main process's GPU: "
            "runner.num_gpus_per_learner with runner.num_learners 0); remove it or set "
            "runner.num_env_runners >= 1")
    if not run.environment.device.startswith("cuda"):
        return
    if r.num_env_runners == 0 and not (r.num_learners == 0 and r.num_gpus_per_learner > 0):
        raise ExperimentError(
            "environment.device cuda with runner.num_env_runners 0 samples in the trial's main "
            "process, which Ray gives a GPU only with runner.num_learners 0 and "
            "runner.num_gpus_per_learner > 0 (e.g. 0.5); set that, or use "
            "runner.num_env_runners >= 1 with runner.num_gpus_per_env_runner > 0")
    if r.num_env_runners > 0 and r.num_gpus_per_env_runner == 0:
        raise ExperimentError(
            f"environment.device cuda with runner.num_env_runners {r.num_env_runners}: Ray "
            "hides the GPU from EnvRunners that ask for none; set "
            "runner.num_gpus_per_env_runner > 0 (e.g. 0.5 / num_env_runners on one GPU)")


def check_placement(run: RunSettings, config: Any, *, local_cpus: int | None,
                    cluster: dict[str, float] | None = None) -> str | None:
    """Whether a trial of ``config`` can ever be placed; an error or a warning line.

    Args:
        run: The run's settings (for the messages).
        config: Its ``PPOConfig``.
        local_cpus: The CPUs the private local Ray will have (``None`` with a cluster).
        cluster: With ``--ray-address``: the cluster's ``ray.cluster_resources()``.

    Returns:
        A warning line for a cluster that lacks the CPUs now (it may autoscale), else None.

    Raises:
        ExperimentError: More GPUs than the machine (or cluster) has, or, on a local Ray,
            more CPUs per trial than it has.
    """
    need = trial_resources(config)
    if cluster is None:
        import torch

        gpus = torch.cuda.device_count() if torch.cuda.is_available() else 0
        where = f"this machine has {machine_devices()}"
    else:
        gpus = cluster.get("GPU", 0.0)
        where = f"the cluster has {gpus:g} GPU(s)"
    if need.gpus > gpus:
        r = run.runner
        raise ExperimentError(
            f"runner.num_gpus_per_learner {r.num_gpus_per_learner:g} / "
            f"runner.num_gpus_per_env_runner {r.num_gpus_per_env_runner:g}: a trial needs "
            f"{need.describe(run)}, {where}; lower them (fractions share one GPU, see "
            f"docs/gpu.md) or set them to 0")
    if cluster is None:
        if need.cpus > (local_cpus or 0):
            raise ExperimentError(
                f"a trial needs {need.describe(run)} but the local Ray has {local_cpus} CPU(s) "
                f"(this machine: {os.cpu_count()} cores), so it would wait for ever; start it "
                f"with --num-cpus {int(-(-need.cpus // 1))} (oversubscribes the cores) or lower "
                f"runner.num_learners / runner.num_env_runners")
        return None
    cpus = cluster.get("CPU", 0.0)
    if need.cpus > cpus:
        return (f"warning: a trial needs {need.describe(run)} and the cluster has {cpus:g} "
                f"CPU(s) now; it waits until the cluster grows (lower runner.num_learners / "
                f"runner.num_env_runners to fit)")
    return None
