# yaml-language-server: $schema=../docs/scenario.schema.json
# crowd1000 on unicycle robots with a lidar in their own frame: each drives
# along its heading, turns at most 3 rad/s, and its rays turn with it. The
# scale benchmark of steered drives in `swarmphys bench`
# (target: at least 100 steps/s on one core). A steered robot costs a gear
# joint and a re-aimed control body per substep (docs/notes/performance.md), so
# this crowd accepts overlaps of a fifth of a radius, as crowd10000 does.
name: crowd1000_unicycle
description: 1000 unicycle robots in a 32 × 32 grid cross an obstacle field.
seed: 4
dt: 0.1
max_steps: 8000
physics: {max_overlap: 0.2}   # as crowd10000: contacts within a fifth of a radius
arena: {size: [60.0, 30.0], walls: true}
robots:
  count: 1000
  formation: {type: grid, center: [10.0, 15.0], spacing: 0.4}   # a 12.4 m square block
  radius: 0.1
  max_speed: 1.0
  max_force: 10.0
  drive: {type: unicycle, max_angular_speed: 3.0, heading_gain: 4.0}   # rad/s, 1/s
  lidar: {rays: 12, range: 0.5, frame: robot}   # the rays turn with the robot
obstacles:
  - {type: circle, center: [24.0, 15.0], radius: 1.5}
  - {type: circle, center: [30.0, 8.0], radius: 1.0}
  - {type: box, center: [30.0, 22.0], size: [3.0, 1.5], angle: 0.5}     # angle in rad
  - {type: polygon, points: [[36.0, 12.0], [38.0, 13.0], [37.0, 16.0], [35.5, 14.5]]}
  - {type: wall, points: [[42.0, 4.0], [43.0, 9.0], [42.0, 13.0]], thickness: 0.1}
target: {center: [52.0, 15.0], radius: 4.0, on_arrival: remove}
leader: {type: virtual}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.05, mode: perpendicular}
  move_to_goal: {weight: 0.3, speed: 1.0}
collisions: {crash_speed: null, debounce_steps: 5}
stall: {steps: 500, distance: 0.01}
