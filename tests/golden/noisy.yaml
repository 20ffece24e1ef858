# A noisy, communication-limited square9 for tests/test_golden.py: lidar noise
# and dropout, a limited and lossy radio, and one fault of every kind that
# changes the world or the sensors (scheduled and probabilistic).
name: noisy_square9
seed: 7
dt: 0.1
max_steps: 1200
physics: {substeps: 4, damping: 0.9, iterations: 10}
arena: {size: [8.0, 6.0], walls: true}
robots:
  count: 9
  formation: {type: grid, center: [1.5, 3.0], spacing: 0.4, jitter: 0.02}
  radius: 0.1
  max_speed: 1.0
  max_force: 10.0
  lidar: {rays: 12, range: 0.5, noise: 0.02, dropout: 0.05}
obstacles:
  - {type: circle, center: [4.0, 3.0], radius: 0.5}
target: {center: [6.5, 3.0], radius: 1.0, on_arrival: remove}
leader: {type: virtual}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.01, mode: perpendicular}
  move_to_goal: {weight: 0.3, speed: 1.0}
collisions: {crash_speed: 0.9, debounce_steps: 5}
stall: {steps: 300, distance: 0.01}
communication: {range: 0.9, loss: 0.2}
faults:
  - {kind: lidar_degrade, robot: 2, step: 10, noise: 0.05, dropout: 0.3}
  - {kind: motor_weak, robot: 6, step: 20, factor: 0.3}
  - {kind: lidar_off, robot: 0, step: 30}
  - {kind: vanish, robot: 8, step: 40}
  - {kind: fail, robot: 1, probability: 0.01}
  - {kind: leader_loss, step: 80}
