# yaml-language-server: $schema=../docs/scenario.schema.json
# Two groups cross to each other's side: `robots` is a list of groups, each a
# robots block of its own (count, formation, radius, speeds, lidar) with a
# name and its own target. Robot ids run over the groups in order (west 0-5,
# east 6-9). Each group steers by its own virtual leader (leader.scope: group)
# and avoids everything its lidar sees, the other group included.
name: groups
description: Two groups of different size and speed swap sides through the arena's middle.
seed: 1
dt: 0.1
max_steps: 3000
arena: {size: [8.0, 6.0], walls: true}
robots:
  - name: west
    count: 6
    formation: {type: grid, center: [1.2, 3.0], spacing: 0.35}
    radius: 0.1
    max_speed: 0.5
    lidar: {rays: 12, range: 0.5}
    target: {center: [6.8, 3.0], radius: 0.8, on_arrival: remove}
  - name: east
    count: 4
    formation: {type: grid, center: [6.8, 3.0], spacing: 0.5}
    radius: 0.15
    mass: 2.0
    max_speed: 0.3
    lidar: {rays: 16, range: 0.6}
    target: {center: [1.2, 3.0], radius: 0.8, on_arrival: remove}
leader: {type: virtual, scope: group}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.02, mode: perpendicular}
  move_to_goal: {weight: 0.2, speed: 1.0}
collisions: {crash_speed: null, debounce_steps: 5}
stall: {steps: 300, distance: 0.01}
