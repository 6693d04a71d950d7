# VMAS navigation: each agent must reach the landmark of its own colour.
# Reference profile v2 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
base: common.yaml
env: navigation

config:
  num_epochs: 40  # authors' navigation script 63d7d0f
  entropy_coeff: 0.01  # authors' navigation script 63d7d0f
  grad_clip: null  # authors' navigation script 63d7d0f (no clipping)

environment:
  scenario_kwargs:
    n_agents: 4  # authors' navigation script 63d7d0f
    lidar_range: 0.75  # authors' navigation script 63d7d0f
    agent_radius: 0.1  # authors' navigation script 63d7d0f
    shared_rew: false  # authors' navigation script 63d7d0f
    pos_shaping_factor: 1  # authors' navigation script 63d7d0f
    final_reward: 0.1  # authors' navigation script 63d7d0f
    agent_collision_penalty: -0.5  # authors' navigation script 63d7d0f
    observe_all_goals: false  # authors' navigation script 63d7d0f
policy:
  model_config:
    activation: relu  # authors' navigation script 63d7d0f
