# CoHet_team: r_int from the neighbours' dynamics models, on HetGPPO.
# Reference profile v2 (docs/reference_profile.md), reverse_transport; everything else is in
# base/reverse_transport_cohet.yaml and base/common.yaml.
reference_v2_reverse_transport_team:
  base: base/reverse_transport_cohet.yaml
  variant: cohet_team  # this file's variant
