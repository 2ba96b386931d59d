# Fig. 11 (top): the foam's normal damping doubled. Compare with the base design:
#   build/bin/perch run client/examples/vertical-wall.yaml --out out/base
#   build/bin/perch run client/examples/fig11-2x-normal-damping.yaml --out out/2x-normal
#   build/bin/perch compare out/base out/2x-normal --out out/compare-2x-normal
name: fig11-2x-normal-damping
extends: vertical-wall.yaml
set: [foam.normal_damping=4.2]
# The base samples foam.normal_damping around 2.1; centre it on the new design instead.
uncertainty:
  - {parameter: wall.normal_damping, kind: truncated_normal, mean: 27, sd: 3, lower: 18, upper: 40}
  - {parameter: foam.normal_damping, kind: log_normal, median: 4.2, log_sd: 0.15}
  - {parameter: gripper.truss.stroke, kind: normal, mean: 0.01065, sd: 0.0005}
  - {parameter: body.inertia, kind: uniform, lower: 2.0e-4, upper: 3.0e-4}
