# Fig. 11 (top): the foam's tangential damping four times larger (b_fx 2.1 -> 8.4 N s/m).
#   build/bin/perch run client/examples/fig11-4x-tangential-damping.yaml --out out/4x-tangential
#   build/bin/perch compare out/base out/4x-tangential --out out/compare-4x-tangential
name: fig11-4x-tangential-damping
extends: vertical-wall.yaml
set: [foam.tangential_damping=8.4]
