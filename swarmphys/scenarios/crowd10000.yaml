# yaml-language-server: $schema=../docs/scenario.schema.json
# Ten thousand robots (a 100 × 100 grid) cross a field of obstacles to a wide
# target: the large-scale benchmark of `swarmphys bench` (target: at least 10
# steps/s on one core, i.e. real time at dt = 0.1 s, under 1 GB of memory).
# Same robots as square9; the arena is 200 × 80 m.
name: crowd10000
description: 10000 robots in a 100 × 100 grid cross an obstacle field.
seed: 5
dt: 0.1
max_steps: 8000
# Pushing crowds may overlap by up to 20 % of a radius (default 10 %): half the
# physics substeps, twice the speed (docs/notes/performance.md; SPEC §1.5 allows 50 %).
physics: {max_overlap: 0.2}
arena: {size: [200.0, 80.0], walls: true}
robots:
  count: 10000
  formation: {type: grid, center: [30.0, 40.0], spacing: 0.4}    # a 39.6 m square block
  radius: 0.1
  max_speed: 1.0
  max_force: 10.0
  lidar: {rays: 12, range: 0.5}
obstacles:
  - {type: circle, center: [75.0, 40.0], radius: 4.0}
  - {type: circle, center: [95.0, 20.0], radius: 3.0}
  - {type: circle, center: [95.0, 60.0], radius: 3.0}
  - {type: box, center: [115.0, 40.0], size: [6.0, 3.0], angle: 0.5}    # angle in rad
  - {type: polygon, points: [[130.0, 25.0], [135.0, 27.0], [133.0, 33.0], [129.0, 30.0]]}
  - {type: wall, points: [[145.0, 50.0], [147.0, 58.0], [145.0, 66.0]], thickness: 0.2}
target: {center: [175.0, 40.0], radius: 12.0, on_arrival: remove}
leader: {type: virtual}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.05, mode: perpendicular}
  move_to_goal: {weight: 0.3, speed: 1.0}
collisions: {crash_speed: null, debounce_steps: 5}
stall: {steps: 500, distance: 0.01}
