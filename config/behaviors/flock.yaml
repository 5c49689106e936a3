# Flocking, thesis section 5.1.1 and Algorithm 5.1: Flock = ⊕(safe-wandering, aggregation, dispersion, homing).
name: flock
description: >
  Sum the outputs of safe-wandering, aggregation, dispersion and homing.
  Aggregation keeps the robots from getting too far from each other (toward
  the centroid of the robots within δ_flock), dispersion keeps them from
  getting too close, safe-wandering keeps each clear of obstacles and homing
  gives the flock its goal.  Weights and thresholds are the flock.* parameters.
root: flock
nodes:
  flock:
    sum:
      - {node: safe_wandering, weight: $flock.w_wander}
      - {node: flock_aggregation, weight: $flock.w_aggregate}
      - {node: flock_dispersion, weight: $flock.w_disperse}
      - {node: homing, weight: $flock.w_home}
  flock_aggregation:
    behavior: aggregation
    params: {aggregate: {delta: $flock.delta_aggregate, sense_range: $flock.delta_flock, stop_when: centroid}}
  flock_dispersion:
    behavior: dispersion
    params: {disperse: {delta: $flock.delta_disperse}}
