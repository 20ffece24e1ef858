# yaml-language-server: $schema=../docs/scenario.schema.json
# Nine robots leave their room through a 1.2 m door to reach a target in the
# next room. The walls come from a PNG (arena.map, 0.05 m per pixel, drawn by
# scripts/office_map.py): its dark pixels become 7 static boxes, one per wall
# piece; contacts with them count as robot–wall collisions ("wall:map").
name: office
description: Nine robots pass a door between two rooms of a PNG floor plan.
seed: 1
dt: 0.1
max_steps: 3000
arena: {map: maps/office.png, resolution: 0.05, walls: true}
robots:
  count: 9
  formation: {type: grid, center: [1.5, 3.0], spacing: 0.4}
  radius: 0.1
  max_speed: 1.0
  max_force: 10.0
  lidar: {rays: 12, range: 0.5}
target: {center: [6.5, 3.0], radius: 0.5, on_arrival: remove}
leader: {type: virtual}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.05, mode: perpendicular}
  move_to_goal: {weight: 0.4, speed: 1.0}
stall: {steps: 500, distance: 0.01}
