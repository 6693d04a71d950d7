# VMAS reverse transport: agents inside a package push it to a goal.
# Reference profile v2 (docs/reference_profile.md): what differs from common.yaml for
# this scenario, from the authors' latest reverse transport script (652e0bb; v1/ follows
# their oldest, 3559972).
# Under the authors' VMAS 1.2 package_mass was ignored (the package weighed 50) and the
# world stepped once per step with collision force 100: vmas_semantics "1.2" does the same,
# so the package_mass below is what their script said, not what their runs had.
base: common.yaml
env: reverse_transport

config:
  num_epochs: 40  # authors' scripts (reverse transport, every version)
  entropy_coeff: 0.01  # authors' scripts (reverse transport, every version)
  grad_clip: null  # authors' scripts (reverse transport, every version; no clipping)

environment:
  vmas_semantics: "1.2"  # authors' VMAS (1.2.11 / 1.2.12): package mass 50, 1 substep
  scenario_kwargs:
    n_agents: 3  # authors' reverse transport script 652e0bb
    # *unclear*: our notes give 652e0bb's agents, mass, radius and beta only
    package_width: 1.0  # authors' reverse transport script 3559972 (kept: *unclear*)
    package_length: 0.5  # authors' reverse transport script 3559972 (kept: *unclear*)
    package_mass: 1  # authors' reverse transport script 652e0bb (ignored under "1.2")
policy:
  model_config:
    activation: relu  # authors' scripts (reverse transport, every version)
