# Kinova Gen2 (j2s6s200), 3D position task (redundancy 3): a vertical circle of
# radius 0.08 m from the SRDF "arm_up" pose.
robot:
  name: kinova
  task: xyz
  q_init: [1.5707, 2.618, 4.712485, 3.1415, 2.618, 0.0]
path:
  type: circle
  radius: 0.08
  center_direction: [0.0, 0.0, -1.0]
  normal: [1.0, 0.0, 0.0]
  duration: 10.0
planner:
  name: pmke
  dt: 0.01
  # GLOBAL converges in about 40 s alone on a 2-core machine; with another run beside it, it reached the
  # default 60 s limit and reported time_limit
  global: {time_limit: 180}
