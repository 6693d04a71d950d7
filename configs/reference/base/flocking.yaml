# VMAS flocking: agents flock around a target while avoiding obstacles.
# Reference profile v2 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
base: common.yaml
env: flocking

config:
  num_epochs: 45  # authors' flocking script 63d7d0f
  use_kl_loss: false  # authors' flocking script 63d7d0f: kl_coeff 0, so no KL term
  kl_coeff: 0.0  # authors' flocking script 63d7d0f
  entropy_coeff: 0.0  # authors' flocking script 63d7d0f
  grad_clip: 40  # authors' flocking script 63d7d0f

environment:
  scenario_kwargs:
    n_agents: 4  # authors' flocking script 63d7d0f
    n_obstacles: 5  # authors' flocking script 63d7d0f
    min_dist_between_entities: 0.10  # authors' flocking script 63d7d0f
    dist_shaping_factor: 1  # authors' flocking script 63d7d0f
    collision_reward: -0.05  # authors' flocking script 63d7d0f
policy:
  model_config:
    activation: tanh  # authors' flocking script 63d7d0f
