# perch optimize: optimize-foam-rebound - the best design found
# evaluation 82 of the search (pareto anchor), objective success area = 10.99 on the search's draws
# base sweep client/examples/vertical-wall-wide.yaml; run it with
#   perch run client/examples/vertical-wall-wide.yaml --model out/optimize-foam-rebound/design.yaml --out DIR
# gain over the base confirmed on 8 fresh seeds: 7.854 [7.817, 7.891] (95%)
foam:
  normal_damping: 2.7755575615628914e-16
  tangential_damping: 8.6802390733476624
rebound:
  stiffness: 11.939531569866036
  damping: 1.2452073267684916
