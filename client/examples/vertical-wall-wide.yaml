# The main job's vertical wall on a wider grid (v_n to 6 m/s, v_t to 2 m/s), for design
# studies whose envelopes outgrow vertical-wall.yaml's grid (a soft rebound spring perches
# up to its edge): client/examples/optimize-foam-rebound.yaml.
#   build/bin/perch run client/examples/vertical-wall-wide.yaml --out out/wide
name: vertical-wall-wide
extends: vertical-wall.yaml
normal_velocity: {min: 0.2, max: 6.0, count: 30}       # m/s towards the wall
tangential_velocity: {min: 0.0, max: 2.0, count: 21}   # m/s along it (up)
