# MPE simple spread (VMAS port): agents spread over the landmarks.
# Reference profile v1 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
# VMAS 1.5.2 counts simple spread's landmark term once per agent, so returns are about
# n_agents times those of the VMAS 1.2 the authors ran.
base: common.yaml
env: mpe/simple_spread

config:
  num_epochs: 40  # authors' late simple spread script
  entropy_coeff: 0.01  # authors' late simple spread script
  grad_clip: null  # authors' late simple spread script (no clipping)

environment:
  scenario_kwargs:
    n_agents: 3  # authors' late simple spread script
    obs_agents: true  # authors' late simple spread script
policy:
  model_config:
    activation: relu  # authors' late simple spread script
