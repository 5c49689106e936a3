# Foraging, thesis section 5.1.2: the temporal combination of Table 5.1.
name: forage
description: >
  Foraging as a temporal combination of safe-wandering, dispersion, following
  and homing with pickup-puck and drop-puck, switched by Table 5.1 (all 32
  rows, in the thesis's order).  Kin are robots with the same puck state
  (radio).  Avoidance is left out of the table and overrides it wherever
  sensed; robots of the other puck state are avoided by radio, kin are
  followed.  Foraging is initiated by dispersion for forage.initial_dispersion
  seconds.
root: foraging
nodes:
  foraging:
    switch:
      conditions: ["at-home?", "have-puck?", "crowded?", "behind-kin?", "sense-puck?"]
      override: [avoidance]
      initial: {node: dispersion, duration: $forage.initial_dispersion}
      table:
        #  at-home? have-puck? crowded? behind-kin? sense-puck?  behavior
        - [0, 0, 0, 0, 0, safe_wandering]
        - [0, 0, 0, 1, 0, following]
        - [0, 0, 1, 0, 0, dispersion]
        - [0, 0, 1, 1, 0, dispersion]
        - [0, 1, 0, 0, 0, homing]
        - [0, 1, 0, 1, 0, following]
        - [0, 1, 1, 0, 0, dispersion]
        - [0, 1, 1, 1, 0, dispersion]
        - [1, 0, 0, 0, 0, safe_wandering]
        - [1, 0, 0, 1, 0, following]
        - [1, 0, 1, 0, 0, dispersion]
        - [1, 0, 1, 1, 0, dispersion]
        - [1, 1, 0, 0, 0, drop_puck]
        - [1, 1, 0, 1, 0, drop_puck]
        - [1, 1, 1, 0, 0, drop_puck]
        - [1, 1, 1, 1, 0, drop_puck]
        - [0, 0, 0, 0, 1, pickup_puck]
        - [0, 0, 0, 1, 1, pickup_puck]
        - [0, 0, 1, 0, 1, pickup_puck]
        - [0, 0, 1, 1, 1, pickup_puck]
        - [0, 1, 0, 0, 1, homing]
        - [0, 1, 0, 1, 1, following]
        - [0, 1, 1, 0, 1, dispersion]
        - [0, 1, 1, 1, 1, dispersion]
        - [1, 0, 0, 0, 1, safe_wandering]
        - [1, 0, 0, 1, 1, following]
        - [1, 0, 1, 0, 1, dispersion]
        - [1, 0, 1, 1, 1, dispersion]
        - [1, 1, 0, 0, 1, drop_puck]
        - [1, 1, 0, 1, 1, drop_puck]
        - [1, 1, 1, 0, 1, drop_puck]
        - [1, 1, 1, 1, 1, drop_puck]
  avoidance:
    behavior: avoidance
    params: {avoid: {agents: non_kin}}
