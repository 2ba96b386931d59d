# Section III-D: the microspine gripper on the same simulated body, launched at a vertical
# roofing shingle with v_n ~ 1.5 m/s and v_t ~ 0.2 m/s: 17 of 20 trials perched.
# One cell, many samples, so the model's success rate has a tight interval to set against
# the paper's 17/20 (Wilson 95%: 0.64-0.95).
#   build/bin/perch run client/examples/microspine-trial.yaml --out out/microspine
name: microspine-trial
seed: 17
samples_per_cell: 2000
configurations:
  - {name: vertical, gripper: microspine}
normal_velocity: {values: [1.5]}
tangential_velocity: {values: [0.2]}
# A thrown / launched gripper: larger scatter than the dry-adhesive launcher sweeps.
scatter: {normal_velocity: 0.15, tangential_velocity: 0.1, pitch: 5.0}
uncertainty:
  - {parameter: wall.normal_damping, kind: truncated_normal, mean: 27, sd: 3, lower: 18, upper: 40}
  - {parameter: gripper.truss.stroke, kind: normal, mean: 0.019, sd: 0.001}
