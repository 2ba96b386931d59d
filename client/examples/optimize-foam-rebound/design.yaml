# perch optimize: optimize-foam-rebound - the best design found
# evaluation 76 of the search (local), objective success area = 10.985 on the search's draws
# base sweep client/examples/vertical-wall-wide.yaml; run it with
#   perch run client/examples/vertical-wall-wide.yaml --model out/optimize-foam-rebound/design.yaml --out DIR
# gain over the base confirmed on 8 fresh seeds: 7.853 [7.817, 7.889] (95%)
foam:
  normal_damping: 0.0016662940726855369
  tangential_damping: 7.033170119909709
rebound:
  stiffness: 10
  damping: 1.2323044051202416
