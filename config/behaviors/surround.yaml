# Surrounding, thesis section 5.1.1 and Figure 5-5: Surround = ⊕(aggregation, following).
name: surround
description: >
  Sum aggregation (toward the robots sensed by radio) and following (of a kin
  robot ahead): robots close in on a group and queue around it.  As in every
  compound, avoidance of obstacles and robots overrides the sum where sensed.
root: surround
nodes:
  surround:
    switch:
      conditions: []
      override: [avoidance]
      table:
        - [surround_sum]
  surround_sum:
    sum:
      - {node: aggregation, weight: $surround.w_aggregate}
      - {node: following, weight: $surround.w_follow}
