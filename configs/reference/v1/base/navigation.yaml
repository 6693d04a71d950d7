# VMAS navigation: each agent must reach the landmark of its own colour.
# Reference profile v1 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
base: common.yaml
env: navigation

config:
  num_epochs: 40  # authors' late navigation script
  entropy_coeff: 0.01  # authors' late navigation script
  grad_clip: null  # authors' late navigation script (no clipping)

environment:
  scenario_kwargs:
    n_agents: 4  # authors' late navigation script
    lidar_range: 0.75  # authors' late navigation script
    agent_radius: 0.1  # authors' late navigation script
    shared_rew: false  # authors' late navigation script
    pos_shaping_factor: 1  # authors' late navigation script
    final_reward: 0.1  # authors' late navigation script
    agent_collision_penalty: -0.5  # authors' late navigation script
    observe_all_goals: false  # authors' late navigation script
policy:
  model_config:
    activation: relu  # authors' late navigation script
