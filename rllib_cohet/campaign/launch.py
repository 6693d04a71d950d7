"""How a job runs: the ``rllib train`` (or beta search) subprocess, and a build-only check.

Every run is one ``rllib train -f configs/<profile>/<scenario>_<variant>.yaml`` in a
subprocess, one seed each, with ``--set`` overrides for the budget; a search job is one
``tune_experiments/beta_search.py`` over its beta and every search seed.
"""

from __future__ import annotations

import json
import sys

from rllib_cohet.campaign.constants import ROOT
from rllib_cohet.campaign.job import Job
from rllib_cohet.campaign.options import CampaignOptions
from rllib_cohet.runs import ITERATION


def evaluation_overrides(job: Job, options: CampaignOptions) -> tuple[str, ...]:
    """The ``--set`` overrides that turn on a run's held-out evaluation (Table 1 and 3 runs
    of at least ``--eval-interval`` iterations; none for a search or with interval 0).

    Every evaluation's episodes and, at the end, the absolute metric of the best checkpoint
    (10 x the episodes) go to the trial's ``marl_eval.json`` (``evaluation.write_json``); all
    checkpoints are kept (``num_to_keep: null``), so the best one is still there at the end.
    """
    if job.kind == "search" or not 0 < options.eval_interval <= job.iterations:
        return ()
    return (f"evaluation.interval={options.eval_interval}",
            f"evaluation.episodes={options.eval_episodes}", "evaluation.write_json=true",
            "checkpoint_config.num_to_keep=null")


def _sets(job: Job, options: CampaignOptions) -> list[str]:
    return [x for o in (*job.overrides, f"runner.seed={job.seed}",
                        f"checkpoint_config.checkpoint_frequency={options.checkpoint_freq}",
                        *evaluation_overrides(job, options))
            for x in ("--set", o)]


def command(job: Job, options: CampaignOptions, state: str) -> list[str]:
    """The subprocess that runs ``job`` (``state``: ``new`` or ``resume``)."""
    storage = str(job.storage(options.results))
    config = str(ROOT / job.config)
    ray_flags = (["--ray-address", options.ray_address] if options.ray_address
                 else ["--num-cpus", str(options.cpus_per_job)])
    if job.kind == "search":
        cmd = [sys.executable, str(ROOT / "tune_experiments" / "beta_search.py"),
               "--config", config, "--betas", *(f"{b:g}" for b in job.betas),
               "--seeds", str(len(options.search_seeds)), "--iterations", str(job.iterations),
               "--storage-path", storage, "--name", job.key, *ray_flags,
               *_sets(job, options), "--set", f"intrinsic.beta_mode={job.beta_mode}"]
        return [*cmd, "--resume"] if state == "resume" else cmd
    cmd = [sys.executable, "-m", "rllib_cohet.cli", "train", "-f", config,
           "--storage-path", storage]
    if state == "resume":
        return [*cmd, "--resume", *ray_flags]
    return [*cmd, "--stop", json.dumps({ITERATION: job.iterations}), "--num-samples", "1",
            *ray_flags, *_sets(job, options)]


def build_all(jobs: list[Job], options: CampaignOptions) -> list[str]:
    """Builds every job's ``PPOConfig`` in-process (validation only); returns the failures."""
    from rllib_cohet.experiment import build_config, load_experiment
    from rllib_cohet.settings import ExperimentError

    failed = []
    for job in jobs:
        overrides = [*job.overrides, f"runner.seed={job.seed}",
                     *evaluation_overrides(job, options)]
        if job.kind == "search":
            overrides += [f"intrinsic.beta={job.betas[0]:g}",
                          f"intrinsic.beta_mode={job.beta_mode}"]
        try:
            config = build_config(load_experiment(ROOT / job.config, overrides))
            print(f"  built {job.key}: batch {config.train_batch_size_per_learner}, "
                  f"minibatch {config.minibatch_size}, {config.num_epochs} epochs, "
                  f"{len(config.policies)} agents", flush=True)
        except ExperimentError as e:
            print(f"  FAILED {job.key}: {e}", flush=True)
            failed.append(job.key)
    return failed
