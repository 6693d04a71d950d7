# VMAS flocking: agents flock around a target while avoiding obstacles.
# Reference profile v1 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
base: common.yaml
env: flocking

config:
  num_epochs: 45  # authors' late flocking script
  use_kl_loss: false  # authors' late flocking script: kl_coeff 0, so no KL term
  kl_coeff: 0.0  # authors' late flocking script
  entropy_coeff: 0.0  # authors' late flocking script
  grad_clip: 40  # authors' late flocking script

environment:
  scenario_kwargs:
    n_agents: 4  # authors' late flocking script
    n_obstacles: 5  # authors' late flocking script
    min_dist_between_entities: 0.10  # authors' late flocking script
    dist_shaping_factor: 1  # authors' late flocking script
    collision_reward: -0.05  # authors' late flocking script
policy:
  model_config:
    activation: tanh  # authors' late flocking script
