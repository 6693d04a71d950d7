# CoHet_team (on HetGPPO) trains on MyScenario from my_scenarios.py, next to this file:
#   cd docs/examples && rllib train -f my_scenario.yaml
my_scenario:
  env: my_scenarios:MyScenario   # package.module:ClassName, imported from the working dir
  run: PPO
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
    scenario_kwargs: {n_agents: 3}              # read by make_world
    heterogeneity: {radius: [0.04, 0.06, 0.08]} # one value per agent
    max_steps: 50
  policy:
    comm_radius: 0.5
    model_config: {hidden: [32], z_dim: 16, h_dim: 16}
  intrinsic:
    dynamics_hidden: 32
