# Fig. 11 (bottom): a rebound spring of one sixth the stiffness (150 -> 25 N/m) and no
# damping foam (read as the foam's damping removed: ASSUMPTIONS.md). Without foam damping
# the base's uncertainty on it is dropped.
#   build/bin/perch run client/examples/fig11-soft-rebound-no-foam-damping.yaml --out out/soft
#   build/bin/perch compare out/base out/soft --out out/compare-soft
name: fig11-soft-rebound-no-foam-damping
extends: vertical-wall.yaml
set: [rebound.stiffness=25, foam.normal_damping=0, foam.tangential_damping=0]
uncertainty:
  - {parameter: wall.normal_damping, kind: truncated_normal, mean: 27, sd: 3, lower: 18, upper: 40}
  - {parameter: gripper.truss.stroke, kind: normal, mean: 0.01065, sd: 0.0005}
  - {parameter: body.inertia, kind: uniform, lower: 2.0e-4, upper: 3.0e-4}
