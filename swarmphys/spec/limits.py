"""The bounds of a scenario's numbers (docs/reference/scenario-format.md, "Bounds").

Each keeps the physics and the controller finite; none is near a real swarm.
Every bound is defined here once; the models (:mod:`swarmphys.spec.scenario` and its
sections) and the behaviors' parameter models use them.
"""

from __future__ import annotations

import math

MIN_READING = 1e-3
"""Readings are floored at 1 mm before ``gain / d`` (SPEC §1.3)."""
MAX_LENGTH = 1e9
"""Largest coordinate magnitude or length, m (1000 × the largest arena): squares of
distances, which pymunk and the lidar form, stay below 1e18."""
ARENA_MIN, ARENA_MAX = MIN_READING, 1e6
"""Arena sides, m: from the 1 mm floor of lidar readings (SPEC §1.3) to 1000 km."""
RESOLUTION = 1e-9
"""Smallest size of a shape (robot radius, obstacle sizes, wall segments and
thickness) relative to the arena's larger side L. Doubles round a coordinate of
size L to 1.1e-16·L, so a size ≥ 1e-9·L keeps seven significant digits in every
difference of coordinates, and the contact slop (1 % of the radius) five."""
MASS_MIN, MASS_MAX = 1e-150, 1e150
"""Robot mass, kg. Chipmunk's pivot joint (the actuator) inverts a 2×2 effective
mass whose determinant is 1/m²; outside about [1.3e-154, 6.7e153] kg that overflows
(the joint then applies no force: the robot never moves) or underflows (NaN)."""
DT_MIN = 1e-6
"""Shortest control period, s: pymunk divides overlaps by the substep (≥ dt / 1000)."""
STEP_REACH = 1e3
"""A robot at ``max_speed`` moves at most this many arena sides in one step."""
COLLISION_SLOP_FRACTION = 0.01
"""Allowed contact penetration, as a fraction of the robot radius (pymunk's slop);
``physics.max_overlap`` below it would ask for more than the solver resolves."""
MAX_ROBOTS = 100_000
"""Most robots a scenario may have (``crowd10000.yaml`` has 10,000)."""
MAX_OBSTACLE_SHAPES = 10_000
"""Most obstacle shapes: a circle, box or polygon is one, a wall of k points k − 1.
pymunk's static bounding-box tree inserts coincident or nested shapes in time
proportional to those already there (docs/reference/scenario-format.md)."""
MAX_POLYGON_POINTS = 100
MAX_GROUPS = 1000
"""Most groups in a ``robots`` list."""
MAX_WAYPOINTS = 10_000
"""Most waypoints of one group."""
MAX_STALL_BYTES = 2**30
"""Memory of the stall window: (stall.steps + 1) × robots × 16 bytes at most."""
MAX_WEIGHT = 1e6
"""Largest behavior weight; with the parameter bounds below a weighted velocity is at
most 1e18 m/s before the clip to ``max_speed``, so the sum stays finite."""
MAX_GAIN = 1e9
"""Largest behavior speed (m/s) or gain (m²/s, 1/s)."""
FULL_CIRCLE = 2 * math.pi
FULL_CIRCLE_TOLERANCE = 1e-4
"""A field of view within this many radians of 2π is a full circle (so that
``angle_start: -3.1416, angle_end: 3.1416`` means all around, without a duplicate ray)."""
MIN_FIELD_OF_VIEW = FULL_CIRCLE_TOLERANCE
"""Narrowest field of view, rad: 1,440 rays over it are still 7e-8 rad apart, far above
``behaviors.SIDE_EPS`` (1e-9), so the avoid rule tells every ray's side apart."""
MAX_RAYS = 1440
MAX_ANGULAR_SPEED = 1e6
"""Largest ``motion.angular_velocity`` magnitude, rad/s."""
