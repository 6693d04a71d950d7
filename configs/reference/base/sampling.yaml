# VMAS sampling: agents collect one-time rewards from a density on a grid.
# Reference profile v2 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
base: common.yaml
env: sampling

config:
  num_epochs: 45  # authors' sampling script 63d7d0f
  entropy_coeff: 0.0  # authors' sampling script 63d7d0f
  grad_clip: 40  # authors' sampling script 63d7d0f

environment:
  scenario_kwargs:
    n_agents: 3  # authors' sampling script 63d7d0f
    lidar_range: 0.75  # authors' sampling script 63d7d0f
    # shared_rew: the VMAS default (true), as in the authors' sampling script 63d7d0f
policy:
  model_config:
    activation: tanh  # authors' sampling script 63d7d0f
