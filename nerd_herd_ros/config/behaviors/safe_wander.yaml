# Safe-wandering, thesis section 4.4.1, Algorithm 4.3.
name: safe_wander
description: >
  Keep moving while keeping clear of other robots (radio, Algorithm 4.1) and of
  everything else (IRs and contact switches, Algorithm 4.2); otherwise move
  forward by d_forward and turn randomly.
root: safe_wandering
nodes:
  safe_wandering: {behavior: safe_wandering}
