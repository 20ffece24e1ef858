# yaml-language-server: $schema=../../docs/scenario.schema.json
# The question of issue 15 as one scenario: the paper's experiment
# (scenarios/paper/square9.yaml) on differential-drive robots
# (paper/square9_differential.yaml, e-puck proportions) whose lidar looks only
# ahead: 7 rays 30° apart over [-90°, +90°] of the heading, both edges
# included, turning with the robot (robots.lidar.frame: robot). What is behind
# is not seen. docs/guide/reproduction.md ("Other robots") runs the claims on
# it: 0.12 of 9 robots arrive per run, against 0.89 for the paper's robots.
name: paper-square9-differential-front180
description: The paper's nine-robot square on differential-drive robots with a 180° front lidar.
seed: 1
dt: 0.1                    # s; one step of the paper
max_steps: 8000            # the paper's slowest run took 7108 steps
physics: {substeps: 4, damping: 0.9, iterations: 10}
arena: {size: [8.0, 6.0], walls: false}   # open floor: no border to slide along
robots:
  count: 9
  formation: {type: grid, center: [1.5, 3.0], spacing: 0.4, jitter: 0.02}   # seeded jitter, m
  radius: 0.1
  mass: 1.0
  max_speed: 0.3           # m/s, the robot's top speed
  max_force: 10.0
  friction: 0.5
  elasticity: 0.2
  drive: {type: differential, wheel_base: 0.15, heading_gain: 4.0}   # m, 1/s
  lidar: {rays: 7, range: 0.5, noise: 0.0, dropout: 0.0, frame: robot,
          angle_start: -1.5707963267948966, angle_end: 1.5707963267948966}   # rad
obstacles:
  - {type: circle, center: [4.0, 3.0], radius: 0.6}
target: {center: [6.5, 3.0], radius: 1.0, on_arrival: remove}
leader: {type: virtual}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.001, mode: perpendicular}   # w1; |V| = gain / d, m²/s
  move_to_goal: {weight: 0.2, speed: 0.1}                           # w2; |V| = speed
collisions: {crash_speed: 0.001, debounce_steps: 5}
stall: {steps: 300, distance: 0.01}
communication: {range: null, loss: 0.0}
faults: []
