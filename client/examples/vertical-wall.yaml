# The aligned vertical wall of Fig. 9 (top panel) with parameter uncertainty and launcher
# scatter: the README's main job.
#   build/bin/perch run client/examples/vertical-wall.yaml --out out/vertical-wall
name: vertical-wall
seed: 2014
samples_per_cell: 20
configurations: [vertical]
normal_velocity: {min: 0.2, max: 3.7, count: 36}       # m/s towards the wall
tangential_velocity: {min: 0.0, max: 1.0, count: 21}   # m/s along it (up)
# Launcher scatter about each commanded cell value (1 sigma).
scatter: {normal_velocity: 0.05, tangential_velocity: 0.05, pitch: 2.0}
# Parameters the paper gives only approximately or we had to choose (ASSUMPTIONS.md).
uncertainty:
  - {parameter: wall.normal_damping, kind: truncated_normal, mean: 27, sd: 3, lower: 18, upper: 40}
  - {parameter: foam.normal_damping, kind: log_normal, median: 2.1, log_sd: 0.15}
  - {parameter: gripper.truss.stroke, kind: normal, mean: 0.01065, sd: 0.0005}
  - {parameter: body.inertia, kind: uniform, lower: 2.0e-4, upper: 3.0e-4}
