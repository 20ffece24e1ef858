# yaml-language-server: $schema=../../docs/scenario.schema.json
# The paper's experiment on rigid bodies (pymunk contacts push back), with the
# values the paper leaves open fitted to its Tables 1–2 and the zeros they imply
# by `swarmphys calibrate` (docs/guide/reproduction.md, "Calibration"): the best
# rigid trial (number 10 of 15) of
#   swarmphys calibrate --out cal-rigid --scenario paper/square9 --seeds 3
#     --report-seeds 5 --zeros 80 --param gain --param lidar_range --param obstacle_radius
#     --param target_radius --param spacing --param max_speed --param crash_robot_robot
#     --param crash_robot_obstacle --param max_force
# Fit seeds 1–3 (119 cells): loss 1.993 (mae 0.85, zeros 0.33, recall 0.79, precision 0.79, steps error 23.8 %, claims 3/7)
# Fresh seeds 4–8:           loss 1.706 (mae 0.95, zeros 0.32, recall 0.79, precision 0.79, steps error 15.2 %, claims 5/7)
# Fitted (★) values are kept at full precision: this file is that trial, bit for bit.
# The weights below are square9.yaml's; `swarmphys reproduce --calibrated` sweeps them.
name: paper-calibrated-rigid
description: The paper's nine-robot square going around one obstacle to a target (§4), on rigid bodies, calibrated to its tables.
seed: 1
dt: 0.1                    # s; one step of the paper
max_steps: 8000            # the paper's slowest run took 7108 steps
physics: {substeps: 4, damping: 0.9, iterations: 10}
arena: {size: [8.0, 6.0], walls: false}   # open floor: no border to slide along
robots:
  count: 9
  formation: {type: grid, center: [1.5, 3.0], spacing: 0.4986507278748567, jitter: 0.02}   # ★ spacing 0.50 m (was 0.4)
  radius: 0.1
  mass: 1.0
  max_speed: 0.44547176896492563   # ★ 0.45 m/s (was 0.3): no clipping of the goal pull
  max_force: 3.59765320788         # ★ 3.6 N (was 10): a weak actuator, pushed aside by contacts
  friction: 0.5
  elasticity: 0.2
  lidar: {rays: 12, range: 0.7194657858925144, noise: 0.0, dropout: 0.0}   # ★ 0.72 m (was 0.5)
obstacles:
  - {type: circle, center: [4.0, 3.0], radius: 0.862937727931405}   # ★ 0.86 m (was 0.6)
target: {center: [6.5, 3.0], radius: 1.4615416719196186, on_arrival: remove}   # ★ 1.46 m (was 1.0)
leader: {type: virtual}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.0011289438688762597, mode: perpendicular}   # w1; ★ gain 0.0011 m²/s (was 0.001)
  move_to_goal: {weight: 0.2, speed: 0.1}                                             # w2; |V| = speed
collisions:
  crash_speed: {robot_robot: 0.004620003867394236, robot_obstacle: 0.06221668776864172, robot_wall: 0.001}   # ★ m/s (was 0.001 each): slow touches of the obstacle are slides, not crashes
  debounce_steps: 5
stall: {steps: 300, distance: 0.01}
communication: {range: null, loss: 0.0}
faults: []
