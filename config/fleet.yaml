# The default fleet of `nerd_herd fleet` (every value here is also a flag: --robots, --task, ...).
# Sections: fleet (FleetConfig), world (SimConfig overrides, as in world.yaml), behavior (BehaviorParams
# overrides for every behavior_node), learner (LearnerParams overrides for every learner_node).
fleet:
  robots: 7
  task: forage
  duration: 180.0
  seed: 0
  mode: lockstep
  real_time_factor: 1.0
  processes: one
  executor: events
  learners: auto
  learning_strategy: progress
  record: ""
  picture: ""
  lockstep_timeout: 2.0
world: {}
behavior: {}
learner: {}
