# yaml-language-server: $schema=../docs/scenario.schema.json
# A hundred robots cross a field of obstacles of every kind: circles, a
# rotated box, a polygon and a wall. A bigger arena, same robots as square9.
name: crowd100
description: 100 robots in a 10 × 10 grid cross an obstacle field.
seed: 3
dt: 0.1
max_steps: 8000
arena: {size: [20.0, 12.0], walls: true}
robots:
  count: 100
  formation: {type: grid, center: [3.0, 6.0], spacing: 0.4}
  radius: 0.1
  max_speed: 1.0
  max_force: 10.0
  lidar: {rays: 12, range: 0.5}
obstacles:
  - {type: circle, center: [8.0, 6.0], radius: 0.8}
  - {type: circle, center: [11.0, 3.5], radius: 0.6}
  - {type: box, center: [11.0, 8.5], size: [1.2, 0.6], angle: 0.5}    # angle in rad
  - {type: polygon, points: [[13.5, 5.0], [14.5, 5.5], [14.0, 6.8], [13.2, 6.2]]}
  - {type: wall, points: [[15.5, 1.0], [16.0, 3.0], [15.5, 4.5]], thickness: 0.1}
target: {center: [17.5, 6.0], radius: 1.2, on_arrival: remove}
leader: {type: virtual}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.05, mode: perpendicular}
  move_to_goal: {weight: 0.3, speed: 1.0}
collisions: {crash_speed: null, debounce_steps: 5}
stall: {steps: 500, distance: 0.01}
