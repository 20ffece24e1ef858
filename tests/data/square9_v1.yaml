# yaml-language-server: $schema=../../docs/scenario.schema.json
# square9.yaml as it was before it became the calibrated paper experiment (issue 13):
# fast (max_speed 1 m/s, goal speed 1 m/s), no crashes, walls. Tests of the recorder,
# the collision impulses and the soak benchmark need its quick arrivals and its
# contact-rich runs, not the paper's numbers.
# The paper's set-up (§4): nine robots in a 3 × 3 square, twelve lidar rays
# 30° apart, one obstacle between the swarm and the target. Copy this file
# and edit it; `swarmphys validate FILE` checks it, `swarmphys schema` lists
# every key. Units: metres, seconds, kilograms; origin at the lower-left.
name: square9-v1
description: Nine robots in a square go around one obstacle to a target (paper §4).
seed: 1
dt: 0.1                   # control period, s: one "step" of the paper
max_steps: 10000
physics: {substeps: 4, damping: 0.9, iterations: 10}
arena: {size: [8.0, 6.0], walls: true}
robots:
  count: 9
  formation: {type: grid, center: [1.5, 3.0], spacing: 0.4}   # ids row-major, top row first
  radius: 0.1
  mass: 1.0
  max_speed: 1.0          # m/s, the controller's output is clipped to this
  max_force: 10.0         # N, the actuator's limit: contacts push back
  friction: 0.5
  elasticity: 0.2
  lidar: {rays: 12, range: 0.5, noise: 0.0, dropout: 0.0}     # range from the robot's surface
obstacles:
  - {type: circle, center: [4.0, 3.0], radius: 0.5}
# The goal pull points from the leader (the swarm's mean) to the target, so
# it vanishes once the leader sits on the target centre: the target must be
# wide enough for the swarm to reach it around its own centre (SPEC §1.7).
target: {center: [6.5, 3.0], radius: 1.0, on_arrival: remove}
leader: {type: virtual}   # eq. (3): the mean position of the active robots
behaviors:                # V = w1 · V_avoid + w2 · V_goal, eq. (4)
  avoid_collision: {weight: 1.0, gain: 0.01, mode: perpendicular}   # w1; |V| = gain / d, m²/s
  move_to_goal: {weight: 0.2, speed: 1.0}                          # w2
  keep_distance: {weight: 0.0, gain: 1.0}                          # eq. (2); off in the paper
collisions: {crash_speed: null, debounce_steps: 5}
stall: {steps: 500, distance: 0.01}
communication: {range: null, loss: 0.0}
faults: []
