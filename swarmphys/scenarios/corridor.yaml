# yaml-language-server: $schema=../docs/scenario.schema.json
# A swarm squeezes through a 0.8 m gap in a wall to reach a target behind it.
# The wall is two `wall` polylines (thickness in m); contacts with them count
# as robot–wall collisions.
name: corridor
description: Twelve robots pass through a gap between two walls.
seed: 2
dt: 0.1
max_steps: 6000
arena: {size: [8.0, 6.0], walls: true}
robots:
  count: 12
  formation: {type: grid, center: [1.5, 3.0], spacing: 0.35}
  radius: 0.1
  max_speed: 1.0
  max_force: 10.0
  lidar: {rays: 12, range: 0.5}
obstacles:
  - {type: wall, points: [[4.0, 0.0], [4.0, 2.6]], thickness: 0.1}   # lower wall
  - {type: wall, points: [[4.0, 3.4], [4.0, 6.0]], thickness: 0.1}   # upper wall: gap 2.6..3.4
target: {center: [6.5, 3.0], radius: 0.5, on_arrival: remove}
leader: {type: virtual}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.05, mode: perpendicular}
  move_to_goal: {weight: 0.3, speed: 1.0}
collisions: {crash_speed: null, debounce_steps: 5}
stall: {steps: 500, distance: 0.01}
