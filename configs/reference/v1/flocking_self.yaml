# CoHet_self: r_int from the agent's own dynamics model, on HetGPPO.
# Reference profile v1 (docs/reference_profile.md), flocking; everything else is in
# base/flocking_cohet.yaml and base/common.yaml.
reference_flocking_self:
  base: base/flocking_cohet.yaml
  variant: cohet_self  # this file's variant
