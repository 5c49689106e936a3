# Docking, thesis section 5.2.3, Algorithm 5.2.
name: dock
description: >
  If the ground cannot be sensed (a down-pointing IR over the edge), stop;
  if another robot or an obstacle is near, avoid; if all is clear, go forward
  (no random turns: Algorithm 5.2 only goes forward).  Avoiding drops takes
  precedence over the rest.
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
    params: {wander: {max_turn: 0.0}}
