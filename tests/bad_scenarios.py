"""A good scenario file and the edits that make it bad, each with the key, line and words
its error must give: shared by the loader's tests and the command line's."""

GOOD = """\
name: good
arena: {size: [4.0, 2.0], walls: true}
robots:
  count: 2
  formation: {type: line, start: [1.0, 1.0], end: [1.5, 1.0]}
obstacles:
  - {type: circle, center: [3.0, 1.0], radius: 0.2}
behaviors:
  avoid_collision: {weight: 1.0, gain: 0.05}
  move_to_goal: {weight: 0.2}
max_steps: 5
"""


BAD = {
    "wrong type": (("count: 2", "count: two"), "robots.count", 4, ["integer", "'two'"]),
    "unknown key": (("count: 2", "cuont: 2"), "robots.cuont", 4,
                    ["unknown key", "did you mean 'count'"]),
    "unknown top-level key": (("max_steps: 5", "max_step: 5"), "max_step", 11,
                              ["did you mean 'max_steps'"]),
    "negative count": (("count: 2", "count: -3"), "robots.count", 4,
                       ["greater than or equal to 1", "-3"]),
    "negative radius": (("radius: 0.2", "radius: -0.2"), "obstacles.0.radius", 7,
                        ["greater than 0", "-0.2"]),
    "unknown behavior": (("move_to_goal:", "move_to_gaol:"), "behaviors.move_to_gaol", 10,
                         ["unknown behavior 'move_to_gaol'", "move_to_goal"]),
    "bad behavior param": (("gain: 0.05", "gian: 0.05"), "behaviors.avoid_collision.gian",
                           9, ["did you mean 'gain'"]),
    "bad formation type": (("type: line", "type: hexagon"), "robots.formation", 5,
                           ["hexagon", "grid"]),
    "formation key of another type": (("end: [1.5, 1.0]", "spacing: 0.4"),
                                      "robots.formation.end", 5,
                                      ["key missing", "robots.formation.spacing: unknown key"]),
    "not finite": (("max_steps: 5", "dt: .nan"), "dt", 11, ["finite"]),
    "bad literal": (("behaviors:", "target: {on_arrival: vanish}\nbehaviors:"),
                    "target.on_arrival", 8, ["'remove'", "'vanish'"]),
    "leader id out of range": (("max_steps: 5", "leader: {type: robot, id: 2}"), "leader.id",
                               11, ["not a robot id"]),
    "explicit count mismatch": (
        ("formation: {type: line, start: [1.0, 1.0], end: [1.5, 1.0]}",
         "formation: {type: explicit, positions: [[1.0, 1.0], [1.5, 1.0], [2.0, 1.0]]}"),
        "robots", 3, ["3 positions but count is 2"]),
    "lidar field of view of zero width": (
        ("count: 2", "count: 2\n  lidar: {frame: robot, angle_start: 1.0, angle_end: 1.0}"),
        "robots.lidar.angle_end", 5, ["has no width", "angle_end must exceed angle_start"]),
    "lidar field of view a few nanoradians wide": (
        ("count: 2", "count: 2\n  lidar: {angle_start: 1.0, angle_end: 1.000000003}"),
        "robots.lidar.angle_end", 5, ["3e-09 rad", "narrower than 0.0001 rad"]),
    "lidar field of view wider than a circle": (
        ("count: 2", "count: 2\n  lidar: {angle_start: -3.2, angle_end: 3.2}"),
        "robots.lidar.angle_end", 5, ["6.4 rad", "wider than a full circle"]),
    "lidar without rays": (("count: 2", "count: 2\n  lidar: {rays: 0}"), "robots.lidar.rays",
                           5, ["greater than or equal to 1", "0"]),
    "unknown lidar frame": (("count: 2", "count: 2\n  lidar: {frame: body}"),
                            "robots.lidar.frame", 5, ["'world'", "'robot'", "'body'"]),
    "position with three numbers": (
        ("formation: {type: line, start: [1.0, 1.0], end: [1.5, 1.0]}",
         "formation: {type: explicit, positions: [[1.0, 1.0], [1.5, 1.0, 0.0]]}"),
        "robots.formation.positions.1", 5, ["at most 2"]),
    "unknown drive": (("count: 2", "count: 2\n  drive: {type: hovercraft}"), "robots.drive",
                      5, ["'hovercraft'", "'holonomic'", "'unicycle'", "'differential'"]),
    "zero angular speed": (("count: 2", "count: 2\n  drive: {type: unicycle, "
                                        "max_angular_speed: 0}"),
                           "robots.drive.max_angular_speed", 5, ["greater than 0", "found 0"]),
    "negative angular speed": (("count: 2", "count: 2\n  drive:\n    type: differential\n"
                                            "    wheel_base: 0.1\n    max_angular_speed: -1"),
                               "robots.drive.max_angular_speed", 8, ["greater than 0", "-1"]),
    "differential without wheel base": (("count: 2", "count: 2\n  drive: {type: differential}"),
                                        "robots.drive.wheel_base", 5, ["key missing"]),
    "unicycle without angular speed": (("count: 2", "count: 2\n  drive: {type: unicycle}"),
                                       "robots.drive.max_angular_speed", 5, ["key missing"]),
    "drive key of another type": (("count: 2", "count: 2\n  drive:\n    type: unicycle\n"
                                               "    max_angular_speed: 2\n    wheel_base: 0.1"),
                                  "robots.drive.wheel_base", 8,
                                  ["unknown key", "max_angular_speed", "heading_gain"]),
    "closing rule with a steered drive": (
        ("walls: true}\nrobots:\n  count: 2",
         "walls: true}\nphysics: {substep_rule: closing}\nrobots:\n  count: 2\n  drive: "
         "{type: unicycle, max_angular_speed: 1}"),
        "physics.substep_rule", 3, ["unicycle drive turns its command", "use speed"]),
    "drive key on a holonomic drive": (("count: 2", "count: 2\n  drive: {type: holonomic, "
                                                    "heading_gain: 2}"),
                                       "robots.drive.heading_gain", 5, ["unknown key"]),
}
