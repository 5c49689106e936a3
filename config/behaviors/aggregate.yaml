# Aggregation, thesis section 4.4.4 (Algorithm 4.7; two-nearest and potential-field variants).
name: aggregate
description: >
  If the nearest robot is farther than δ_aggregate, go toward the centroid of
  the robots sensed by radio; otherwise stop.  A robot that senses no other
  robot at all (alone?) safe-wanders until it does, since there is no centroid
  to turn to.  Variant and hierarchical version from aggregate.variant and
  aggregate.hierarchical.  IR and contact avoidance overrides.
root: aggregate
nodes:
  aggregate:
    switch:
      conditions: ["alone?"]
      override: [avoid_everything_else]
      table:
        - [0, aggregation]
        - [1, safe_wandering]
