# yaml-language-server: $schema=../docs/scenario.schema.json
# The paper's experiment (§4) at one cell of its Table 1: nine robots in a
# 3 × 3 square, twelve lidar rays 30° apart, a virtual leader, one obstacle
# between the swarm and the target, V = w1 · V_avoid + w2 · V_goal (eq. 4) at
# (w1, w2) = (1.0, 0.3). It is scenarios/paper/calibrated_rigid.yaml — rigid
# bodies, with the values the paper leaves open fitted to its tables by
# `swarmphys calibrate` (docs/guide/reproduction.md) — at that cell.
# Why (1.0, 0.3): the paper has 4 of 9 robots arriving there, in 1714 steps;
# at seed 1 this file has 4 arriving too (at step 1189: the rigid fit's steps
# run ≈ 30 % short at w2 = 0.3), over seeds 1–10 2.6 on average; and a w2 = 0.3
# run is short (≈ 1300 steps, a fraction of a second), the paper's slower
# Table 1 rows (w2 = 0.1, ≈ 5000 steps) are not. Copy this file and edit it;
# `swarmphys validate FILE` checks it, `swarmphys schema` lists every key.
# Units: metres, seconds, kilograms; origin at the lower-left.
name: square9
description: The paper's nine robots going around one obstacle to a target (§4), calibrated, at its Table 1 cell (w1, w2) = (1, 0.3).
seed: 1                   # also jitters the start positions (±2 cm)
dt: 0.1                   # control period, s: one "step" of the paper
max_steps: 8000           # the paper's slowest run took 7108 steps
physics: {substeps: 4, damping: 0.9, iterations: 10}
arena: {size: [8.0, 6.0], walls: false}   # the paper's open floor
robots:
  count: 9
  formation: {type: grid, center: [1.5, 3.0], spacing: 0.4986507278748567, jitter: 0.02}   # ids row-major, top row first
  radius: 0.1
  mass: 1.0
  max_speed: 0.44547176896492563   # m/s, the controller's output is clipped to this
  max_force: 3.59765320788         # N, the actuator's limit: contacts push back
  friction: 0.5
  elasticity: 0.2
  lidar: {rays: 12, range: 0.7194657858925144, noise: 0.0, dropout: 0.0}   # range from the robot's surface
obstacles:
  - {type: circle, center: [4.0, 3.0], radius: 0.862937727931405}
# The goal pull points from the leader (the swarm's mean) to the target, so
# it vanishes once the leader sits on the target centre: the target must be
# wide enough for the swarm to reach it around its own centre (SPEC §1.7).
target: {center: [6.5, 3.0], radius: 1.4615416719196186, on_arrival: remove}
leader: {type: virtual}   # eq. (3): the mean position of the active robots
behaviors:                # V = w1 · V_avoid + w2 · V_goal, eq. (4)
  avoid_collision: {weight: 1.0, gain: 0.0011289438688762597, mode: perpendicular}   # w1; |V| = gain / d, m²/s
  move_to_goal: {weight: 0.3, speed: 0.1}                                             # w2; |V| = speed, m/s
  keep_distance: {weight: 0.0, gain: 1.0}                                             # eq. (2); off in the paper
# A contact faster than these ends the robot's run (it stays as an obstacle):
# robots and walls at a touch, the obstacle only above 6 cm/s (slower, it slides).
collisions:
  crash_speed: {robot_robot: 0.004620003867394236, robot_obstacle: 0.06221668776864172, robot_wall: 0.001}
  debounce_steps: 5
stall: {steps: 300, distance: 0.01}
communication: {range: null, loss: 0.0}
faults: []
