# yaml-language-server: $schema=../../docs/scenario.schema.json
# The paper's fault-tolerance argument (§3), made measurable: nine robots
# follow a PHYSICAL leader, robot 4 (the centre of the square); it
# fails at step 60 and the swarm has no leader left. The
# same swarm with a virtual leader is virtual.yaml. docs/guide/robustness.md
# sweeps the fault step, the seed and the communication range and loss.
name: leader_failure_physical
description: Nine robots, physical leader robot 4; robot 4 fails at step 60.
seed: 1
dt: 0.1
max_steps: 1500
arena: {size: [8.0, 6.0], walls: true}
robots:
  count: 9
  formation: {type: grid, center: [1.5, 3.0], spacing: 0.4, jitter: 0.03}
  radius: 0.1
  max_speed: 1.0
  max_force: 10.0
  lidar: {rays: 12, range: 0.5}
obstacles:
  - {type: circle, center: [4.0, 3.8], radius: 0.4}
target: {center: [6.5, 3.0], radius: 0.8, on_arrival: remove}
leader: {type: robot, id: 4}   # the centre robot leads
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.05, mode: perpendicular}
  move_to_goal: {weight: 0.5, speed: 1.0}
stall: {steps: 200, distance: 0.01}
communication: {range: null, loss: 0.0}
faults:
  - {kind: fail, robot: 4, step: 60}
