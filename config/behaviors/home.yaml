# Homing, thesis section 4.4.5, Algorithm 4.8.
name: home
description: >
  Greedy pursuit of p_home; stop at home.  Avoidance overrides.
root: home
nodes:
  home:
    switch:
      conditions: []
      override: [avoidance]
      table:
        - [homing]
