# Dispersion, thesis section 4.4.3 (Algorithms 4.5, 4.6 and the potential field).
name: disperse
description: >
  Move away from the robots within δ_disperse until none is left, then stop
  (the static dispersed equilibrium of Figures 4-6 and 4-7).  The variant and
  the hierarchical (pecking-order) version are chosen with disperse.variant and
  disperse.hierarchical.  IR and contact avoidance overrides: robots packed
  closer than δ_avoid could not otherwise leave the pack without collisions.
root: disperse
nodes:
  disperse:
    switch:
      conditions: []
      override: [avoid_everything_else]
      table:
        - [dispersion]
