# yaml-language-server: $schema=../../docs/scenario.schema.json
# The paper's experiment in the kinematic contact model (the class of its own
# Python/Pygame simulator: positions advance by V·dt, nothing pushes back), with
# the values the paper leaves open fitted to its Tables 1–2 and the zeros they
# imply by `swarmphys calibrate` (docs/guide/reproduction.md, "Calibration"):
# the best kinematic trial (number 7 of 14) of
#   swarmphys calibrate --out cal-kin --scenario paper/square9_kinematic --seeds 3
#     --report-seeds 5 --zeros 80 --param gain --param lidar_range --param obstacle_radius
#     --param target_radius --param spacing --param max_speed --param crash_robot_robot
#     --param crash_robot_obstacle
# Fit seeds 1–3 (119 cells): loss 1.444 (mae 1.20, zeros 0.004, recall 0.90, precision 1.00, steps error 10.0 %, claims 6/7)
# Fresh seeds 4–8:           loss 1.735 (mae 1.37, zeros 0.003, recall 0.79, precision 1.00, steps error 7.7 %, claims 5/7)
# Fitted (★) values are kept at full precision: this file is that trial, bit for bit.
# The weights below are square9_kinematic.yaml's; `swarmphys reproduce --calibrated`
# sweeps them.
name: paper-calibrated-kinematic
description: The paper's experiment with the contact model of its own simulator (positions advance by V·dt, nothing pushes back).
seed: 1
dt: 0.1                    # s; one step of the paper
max_steps: 8000            # the paper's slowest run took 7108 steps
physics: {contacts: kinematic, substeps: 4, damping: 0.9, iterations: 10}   # substeps, damping, iterations: rigid only
arena: {size: [8.0, 6.0], walls: false}   # open floor: no border to slide along
robots:
  count: 9
  formation: {type: grid, center: [1.5, 3.0], spacing: 0.5965121514177678, jitter: 0.02}   # ★ spacing 0.60 m (was 0.4)
  radius: 0.1
  mass: 1.0
  max_speed: 0.19592016483661262   # ★ 0.196 m/s (was 0.3): clips the goal pull from w2 ≈ 2 on
  max_force: 10.0
  friction: 0.5
  elasticity: 0.2
  lidar: {rays: 12, range: 0.5227830782069669, noise: 0.0, dropout: 0.0}   # ★ 0.52 m (was 0.5)
obstacles:
  - {type: circle, center: [4.0, 3.0], radius: 0.6421180622507279}   # ★ 0.64 m (was 0.6)
target: {center: [6.5, 3.0], radius: 0.9947413621160883, on_arrival: remove}   # ★ 0.99 m (was 1.0)
leader: {type: virtual}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.000728663458680744, mode: perpendicular}   # w1; ★ gain 0.00073 m²/s (was 0.001)
  move_to_goal: {weight: 0.2, speed: 0.1}                                            # w2; |V| = speed
collisions:
  crash_speed: {robot_robot: 0.004232824558620119, robot_obstacle: 0.003047393617736388, robot_wall: 0.001}   # ★ m/s (was 0.001 each): a touch still ends a run
  debounce_steps: 5
stall: {steps: 300, distance: 0.01}
communication: {range: null, loss: 0.0}
faults: []
