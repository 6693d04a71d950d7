# CoHet_self: r_int from the agent's own dynamics model, on HetGPPO.
# Reference profile v1 (docs/reference_profile.md), navigation; everything else is in
# base/navigation_cohet.yaml and base/common.yaml.
reference_navigation_self:
  base: base/navigation_cohet.yaml
  variant: cohet_self  # this file's variant
