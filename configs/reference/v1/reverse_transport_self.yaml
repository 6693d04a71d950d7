# CoHet_self: r_int from the agent's own dynamics model, on HetGPPO.
# Reference profile v1 (docs/reference_profile.md), reverse_transport; everything else is in
# base/reverse_transport_cohet.yaml and base/common.yaml.
reference_reverse_transport_self:
  base: base/reverse_transport_cohet.yaml
  variant: cohet_self  # this file's variant
