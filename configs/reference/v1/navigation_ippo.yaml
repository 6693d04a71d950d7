# IPPO: the HetGPPO agent network with communication off (the authors' IPPO).
# Reference profile v1 (docs/reference_profile.md), navigation; everything else is in
# base/navigation.yaml and base/common.yaml.
reference_navigation_ippo:
  base: base/navigation.yaml
  variant: ippo  # this file's variant
