# IPPO: the HetGPPO agent network with communication off (the authors' IPPO).
# Reference profile v2 (docs/reference_profile.md), flocking; everything else is in
# base/flocking.yaml and base/common.yaml.
reference_v2_flocking_ippo:
  base: base/flocking.yaml
  variant: ippo  # this file's variant
