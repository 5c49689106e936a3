# The learning task of thesis section 8.2.
name: learned
description: >
  Each robot executes the behavior its learner chose (safe-wandering, homing,
  dispersion, resting, in the column order of Tables 8.2 and 8.4), with the
  built-in reflexes: grasp a puck between the fingers (away from home: a
  delivered puck, anywhere in the home region, is not picked up again), drop
  it as soon as the robot is at home, and avoid whenever too near an
  obstacle.
root: learned
nodes:
  learned:
    switch:
      conditions: ["at-home?", "have-puck?", "sense-puck?", "in-home-region?"]
      override: [avoid_everything_else]
      table:
        - [1, 1, '*', '*', drop_puck]
        - [0, 0, 1, 0, pickup_puck]
        - [0, 0, 1, 1, chosen]
        - [0, 0, 0, '*', chosen]
        - [0, 1, '*', '*', chosen]
        - [1, 0, '*', '*', chosen]
  chosen:
    external: [safe_wandering, homing, dispersion, resting]
