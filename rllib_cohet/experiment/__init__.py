"""Experiment files: YAML (former RLlib tuned-example shape) -> validated settings -> PPOConfig.

One file, one experiment::

    sampling_team:                     # experiment name: results/<name>/ (Tune's folder)
      base: base/defaults.yaml         # optional include, relative to this file
      env: sampling                    # the VMAS scenario (mpe/simple_spread for MPE)
      run: PPO                         # the only algorithm
      stop: {training_iteration: 1000} # Tune stop criteria (new-stack metric names)
      checkpoint_config:               # tune.CheckpointConfig
        checkpoint_frequency: 50
        checkpoint_at_end: true
        num_to_keep: 3
      config:                          # PPO's keys (PPOConfig.training, RLlib's names)
        lr: 5.0e-5
        lambda: 0.9                    # or lambda_
        train_batch_size_per_learner: 6000
      runner:                          # sampling and resources
        num_env_runners: 0
        seed: 0
      variant: cohet_team              # hetgppo | ippo | cohet_team | cohet_self
      intrinsic:                       # CoHet's intrinsic reward (rllib_cohet.settings)
        beta: 0.05

Valid keys, their types and the legacy keys we refuse: :mod:`.schema`; the sections' keys:
:mod:`rllib_cohet.settings`. Composition rules: :mod:`.yaml_io`. :mod:`.loading`:
``load_experiment`` reads and validates a file without importing Ray; ``build_config`` turns
the result into a ``PPOConfig`` through :func:`rllib_cohet.config.build_ppo_config`. Every
user error is a :class:`rllib_cohet.settings.ExperimentError`.
"""

from rllib_cohet.experiment.loading import Experiment, build_config, load_experiment

__all__ = ["Experiment", "build_config", "load_experiment"]
