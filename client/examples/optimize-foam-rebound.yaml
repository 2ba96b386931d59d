# Design optimisation over the foam dampers and the rebound spring (the paper's future work:
# "changes in the damping foam and rebound spring systems"; Fig. 11 tries three by hand).
# Maximises the vertical wall's envelope area (sum of p x cell area) on a wider grid than the
# main job's (the same uncertainty and launcher scatter), keeping the lowest perching v_n at or below 1.0 m/s
# (damping raises the speed needed to latch, Sec. IV-A). The three Fig. 11 variants are
# scored beside the optimum on the same draws and on fresh ones.
#   build/bin/perch optimize client/examples/optimize-foam-rebound.yaml --out out/optimize
#   build/bin/perch run client/examples/vertical-wall-wide.yaml --model out/optimize/design.yaml --out out/best
name: optimize-foam-rebound
extends: vertical-wall-wide.yaml
samples_per_cell: 4          # the search's Monte Carlo size per cell (the sweep has 20)
design:
  - {parameter: foam.normal_damping, lower: 0, upper: 10}        # N s/m (base 2.1)
  - {parameter: foam.tangential_damping, lower: 0, upper: 16}    # N s/m (base 2.1)
  - {parameter: rebound.stiffness, lower: 10, upper: 300}        # N/m (base 150)
  - {parameter: rebound.damping, lower: 0, upper: 2}             # N s/m (base 0)
objective:
  kind: success_area
# A second objective, for a Pareto front: the chance of perching from what a flight
# controller delivers.
second_objective:
  kind: expected_success
  approach: {normal_velocity_mean: 1.6, normal_velocity_sd: 0.3, tangential_velocity_sd: 0.3,
             pitch_sd: 5, samples: 400}
constraints:
  - {figure: min_perch_normal_velocity, max: 1.0}   # m/s
budget: {evaluations: 80, local_fraction: 0.3, fresh_seeds: 8, sensitivity_trajectories: 4,
         pareto_levels: 3, pareto_evaluations: 10}
references:
  - {name: "Fig. 11: 2x normal damping", set: [foam.normal_damping=4.2]}
  - {name: "Fig. 11: 4x tangential damping", set: [foam.tangential_damping=8.4]}
  - {name: "Fig. 11: 1/6 rebound stiffness, no foam damping",
     set: [rebound.stiffness=25, foam.normal_damping=0, foam.tangential_damping=0]}
