# CoHet_self: r_int from the agent's own dynamics model, on HetGPPO.
# Reference profile v1 (docs/reference_profile.md), simple_spread; everything else is in
# base/simple_spread_cohet.yaml and base/common.yaml.
reference_simple_spread_self:
  base: base/simple_spread_cohet.yaml
  variant: cohet_self  # this file's variant
