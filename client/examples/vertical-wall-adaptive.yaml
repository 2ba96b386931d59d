# The vertical-wall grid of Fig. 9 (vertical-wall.yaml: 36 x 21 approach conditions, the
# same model, uncertainty and launcher scatter) with adaptive stopping and boundary
# refinement (client/envelope/ADAPTIVE.md): each point takes 10 trajectories, then 1.5x more
# per round until its 95% always-valid interval lies clear of p = 0.5, or 200; then the
# spacing is halved twice between points of different verdicts. At most 30,000
# trajectories, a fifth of uniform sampling at 200 per point (151,200).
#   build/bin/perch run client/examples/vertical-wall-adaptive.yaml --out out/vertical-wall-adaptive
extends: vertical-wall.yaml
name: vertical-wall-adaptive
adaptive:
  levels: [0.5]       # the success probability that matters (e.g. [0.5, 0.9])
  confidence: 0.95    # of every verdict and interval, simultaneously over the rounds
  min_samples: 10
  max_samples: 200
  budget: 30000       # trajectories, grid and refined points together (0 = no limit)
  depth: 2            # refined down to 1/4 of the grid spacing
