# VMAS joint passage: two agents linked by a rod carry it through a gap.
# Reference profile v1 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
# *unclear*: the authors' joint passage script does not run as published; these are
# the values it sets. The asymmetric package (asym_package, mass_ratio) is the
# scenario's own physical asymmetry and stays.
base: common.yaml
env: joint_passage

config:
  num_epochs: 40  # authors' late joint passage script
  entropy_coeff: 0.0  # authors' late joint passage script
  grad_clip: 40  # authors' late joint passage script

environment:
  scenario_kwargs:
    fixed_passage: true  # authors' late joint passage script
    n_passages: 1  # authors' late joint passage script
    random_start_angle: true  # authors' late joint passage script
    random_goal_angle: true  # authors' late joint passage script
    pos_shaping_factor: 1  # authors' late joint passage script
    rot_shaping_factor: 1  # authors' late joint passage script
    collision_reward: -0.06  # authors' late joint passage script
    energy_reward_coeff: 0  # authors' late joint passage script
    joint_length: 0.5  # authors' late joint passage script
    observe_joint_angle: true  # authors' late joint passage script
    asym_package: true  # authors' late joint passage script
    mass_ratio: 5  # authors' late joint passage script
    mass_position: 0.75  # authors' late joint passage script
    all_passed_rot: true  # authors' late joint passage script
    obs_noise: 0.0001  # authors' late joint passage script
    use_controller: false  # authors' late joint passage script
policy:
  model_config:
    activation: tanh  # authors' late joint passage script
