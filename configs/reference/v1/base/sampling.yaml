# VMAS sampling: agents collect one-time rewards from a density on a grid.
# Reference profile v1 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
base: common.yaml
env: sampling

config:
  num_epochs: 45  # authors' late sampling script
  entropy_coeff: 0.0  # authors' late sampling script
  grad_clip: 40  # authors' late sampling script

environment:
  scenario_kwargs:
    n_agents: 3  # authors' late sampling script
    lidar_range: 0.75  # authors' late sampling script
    # shared_rew: the VMAS default (true), as in the authors' late sampling script
policy:
  model_config:
    activation: tanh  # authors' late sampling script
