# Homing, thesis section 4.4.5, Algorithm 4.8.
name: home
description: >
  Greedy pursuit of p_home; stop at home.  IR and contact avoidance overrides;
  robots are not avoided by radio, since robots already home would otherwise
  keep the last ones out of a small home region.
root: home
nodes:
  home:
    switch:
      conditions: []
      override: [avoid_everything_else]
      table:
        - [homing]
