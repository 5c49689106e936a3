# Docking, thesis section 5.2.3, Algorithm 5.2.
name: dock
description: >
  If the ground cannot be sensed (a down-pointing IR over the edge), stop;
  otherwise safe-wander (avoid robots and obstacles, else go forward).
  Avoiding drops takes precedence over wandering.
root: dock
nodes:
  dock:
    switch:
      conditions: ["ground-lost?"]
      table:
        - [1, avoid_drops]
        - [0, safe_wandering]
