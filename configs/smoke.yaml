# A run that trains in seconds, to check an install or the CLI: CoHet_team on HetGPPO,
# navigation, 4 sub-envs, 200 env steps per iteration, one epoch, small networks.
#   rllib train -f configs/smoke.yaml
smoke:
  base: base/defaults.yaml   # run: PPO, seed 0, checkpoint at the end
  env: navigation
  stop:
    training_iteration: 2
  variant: cohet_team
  config:
    train_batch_size_per_learner: 200
    minibatch_size: 200
    num_epochs: 1
  runner:
    num_envs_per_env_runner: 4
  environment:
    max_steps: 50            # shorter than the paper's 200: episodes end within an iteration
  policy:
    model_config:
      hidden: [32]
      z_dim: 16
      h_dim: 16
  intrinsic:
    dynamics_hidden: 32
