# VMAS reverse transport: agents inside a package push it to a goal.
# Reference profile v1 (docs/reference_profile.md): what differs from common.yaml for
# this scenario.
# package_mass is honoured from VMAS 1.4 on (under the authors' VMAS 1.2 it stayed 50).
base: common.yaml
env: reverse_transport

config:
  num_epochs: 40  # authors' late reverse transport script
  entropy_coeff: 0.01  # authors' late reverse transport script
  grad_clip: null  # authors' late reverse transport script (no clipping)

environment:
  scenario_kwargs:
    n_agents: 8  # authors' late reverse transport script
    package_width: 1.0  # authors' late reverse transport script
    package_length: 0.5  # authors' late reverse transport script
    package_mass: 10  # authors' late reverse transport script
policy:
  model_config:
    activation: relu  # authors' late reverse transport script
