# Docking, thesis section 5.2.3, Algorithm 5.2.
name: dock
description: >
  If the ground cannot be sensed (a down-pointing IR over the edge), stop;
  if another robot or an obstacle is near, avoid; if all is clear, go forward
  (safe-wandering with rare random turns: dock.speed, dock.d_forward, dock.max_turn).
  Avoiding drops takes precedence over the rest.
root: dock
nodes:
  dock:
    switch:
      conditions: ["ground-lost?"]
      table:
        - [1, avoid_drops]
        - [0, go_forward]
  go_forward:
    behavior: safe_wandering
    params:
      wander: {speed: $dock.speed, d_forward: $dock.d_forward, max_turn: $dock.max_turn}
      avoid: {delta_avoid: $dock.delta_avoid}
