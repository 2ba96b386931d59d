# The three panels of Fig. 9 in one sweep: the vertical wall, the vertical wall approached
# with 20 deg misalignment, and the inverted surface (ceiling).
#   build/bin/perch run client/examples/fig9-configurations.yaml --out out/fig9
name: fig9-configurations
extends: vertical-wall.yaml
configurations: [vertical, vertical-20deg, inverted]
