# Following, thesis section 4.4.2 (Algorithm 4.4 and the steer-to-leader law).
name: follow
description: >
  A robot with a kin robot ahead (behind-kin?, from the radio) follows it; a
  robot with nobody ahead leads by safe-wandering.  Avoidance of obstacles
  overrides; kin are not avoided by radio (they are followed, section 5.1.2),
  a leader that comes too close is avoided by the IRs like any obstacle.
root: follow
nodes:
  follow:
    switch:
      conditions: ["behind-kin?"]
      override: [avoidance]
      table:
        - [0, safe_wandering]
        - [1, following]
  avoidance:
    behavior: avoidance
    params: {avoid: {agents: non_kin}}
