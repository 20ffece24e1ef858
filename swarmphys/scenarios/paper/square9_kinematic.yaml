# yaml-language-server: $schema=../../docs/scenario.schema.json
# The kinematic twin of square9.yaml: the same experiment with the contact model
# of the paper's own Python/Pygame simulator (physics.contacts: kinematic): each
# robot's position advances by exactly its clipped command × dt, overlaps are
# contacts (counted, and crashing by the crash policy), nothing pushes back.
# Everything else is square9.yaml's. The paper's experiment (§4–5): nine robots
# in a 3 × 3 square, twelve lidar rays 30° apart with one detection radius, a
# virtual leader (eq. 3), one obstacle between the swarm and the target, and
# V = w1 · V_avoid + w2 · V_goal (eq. 4); reproduce sweeps the two weights.
# Every value the paper leaves open is explained in docs/reproduction.md.
name: paper-square9-kinematic
description: The paper's experiment with the contact model of its own simulator (positions advance by V·dt, nothing pushes back).
seed: 1
dt: 0.1                    # s; one step of the paper
max_steps: 8000            # the paper's slowest run took 7108 steps
physics: {contacts: kinematic, substeps: 4, damping: 0.9, iterations: 10}   # substeps, damping, iterations: rigid only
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
