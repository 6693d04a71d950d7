# VMAS joint passage: two agents linked by a rod carry it through a gap.
# Reference profile v2 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
# *unclear*: the authors' joint passage script does not run as published; these are
# the values it sets (5e97511 changed beta and its mode, base/joint_passage_cohet.yaml).
# The asymmetric package (asym_package, mass_ratio) is the
# scenario's own physical asymmetry and stays.
base: common.yaml
env: joint_passage

config:
  num_epochs: 40  # authors' joint passage script 5e97511
  entropy_coeff: 0.0  # authors' joint passage script 5e97511
  grad_clip: 40  # authors' joint passage script 5e97511

environment:
  # VMAS 1.2.x's wall penalty: each wall contact counted once per passage box (14 boxes)
  vmas_semantics: "1.2"  # authors' VMAS (1.2.11 / 1.2.12)
  scenario_kwargs:
    fixed_passage: true  # authors' joint passage script 5e97511
    n_passages: 1  # authors' joint passage script 5e97511
    random_start_angle: true  # authors' joint passage script 5e97511
    random_goal_angle: true  # authors' joint passage script 5e97511
    pos_shaping_factor: 1  # authors' joint passage script 5e97511
    rot_shaping_factor: 1  # authors' joint passage script 5e97511
    collision_reward: -0.06  # authors' joint passage script 5e97511
    energy_reward_coeff: 0  # authors' joint passage script 5e97511
    joint_length: 0.5  # authors' joint passage script 5e97511
    observe_joint_angle: true  # authors' joint passage script 5e97511
    asym_package: true  # authors' joint passage script 5e97511
    mass_ratio: 5  # authors' joint passage script 5e97511
    mass_position: 0.75  # authors' joint passage script 5e97511
    all_passed_rot: true  # authors' joint passage script 5e97511
    obs_noise: 0.0001  # authors' joint passage script 5e97511
    use_controller: false  # authors' joint passage script 5e97511
policy:
  model_config:
    activation: tanh  # authors' joint passage script 5e97511
