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
      config:                          # RLlib new-stack PPOConfig keys
        lr: 5.0e-5
        lambda: 0.9                    # or lambda_
        train_batch_size_per_learner: 6000
        num_env_runners: 0
        seed: 0
      cohet:                           # this plugin's own settings
        variant: cohet_team            # hetgppo | ippo | cohet_team | cohet_self
        beta: 0.05

Valid keys, their types and the legacy keys we refuse: :mod:`.schema`. Composition rules:
:mod:`.yaml_io`. ``load_experiment`` reads and validates a file without importing Ray;
``build_config`` turns the result into a ``PPOConfig`` through
:func:`rllib_cohet.config.build_ppo_config`. Every user error is an ``ExperimentError``.
"""

from rllib_cohet.experiment.build import build_config
from rllib_cohet.experiment.errors import ExperimentError
from rllib_cohet.experiment.settings import Experiment, load_experiment

__all__ = ["Experiment", "ExperimentError", "build_config", "load_experiment"]
