# yaml-language-server: $schema=../../docs/scenario.schema.json
# The paper's experiment (scenarios/paper/square9.yaml) on unicycle robots: each
# robot drives only along its heading, at v = |V| cos Δθ (never backwards), and
# turns at ω = 4 Δθ, at most 4 rad/s (the differential twin's wheel bound,
# 2 · 0.3 m/s / 0.15 m), instead of pursuing V in any direction. Everything
# else is the paper's scenario; docs/reference/model.md ("Drives") gives the rule.
name: paper-square9-unicycle
description: The paper's nine-robot square on unicycle-drive robots.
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
  drive: {type: unicycle, max_angular_speed: 4.0, heading_gain: 4.0}   # rad/s, 1/s
  lidar: {rays: 12, range: 0.5, noise: 0.0, dropout: 0.0}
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
