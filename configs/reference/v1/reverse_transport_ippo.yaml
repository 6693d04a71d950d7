# IPPO: the HetGPPO agent network with communication off (the authors' IPPO).
# Reference profile v1 (docs/reference_profile.md), reverse_transport; everything else is in
# base/reverse_transport.yaml and base/common.yaml.
reference_reverse_transport_ippo:
  base: base/reverse_transport.yaml
  variant: ippo  # this file's variant
