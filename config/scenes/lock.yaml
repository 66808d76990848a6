# Lock: task 'lock' of the SeGMan paper's Table I.
# Geometry from the authors' scene file src/config/lock/lock.g (commit 9df9be4); schema in README.md, 'Scene files'.
name: lock
title: Lock
bounds: {x_min: -1.95, x_max: 1.95, y_min: -1.95, y_max: 1.95}
agent: {x: 1.6, y: -1.3, radius: 0.2}
goal_object: obj
goal:
  x: 1.6
  y: 1.5
  size: [0.2, 0.2]
relocatable: [obj1, obj2, obj3]
walls:
- {id: outwall_right, x: 0.0, y: -2.0, size: [4.1, 0.1]}
- {id: outwall_back, x: 2.0, y: 0.0, size: [0.1, 4.1]}
- {id: outwall_left, x: 0.0, y: 2.0, size: [4.1, 0.1]}
- {id: outwall_front, x: -2.0, y: 0.0, size: [0.1, 4.1]}
- {id: wall2_h, x: 1.6, y: -0.1, size: [0.8, 0.1]}
objects:
- {id: obj, x: -1.5, y: 1.5, size: [0.3, 0.3]}
- {id: obj1, x: 0.5, y: -1.0, parts: [{x: 0.0, y: 0.0, yaw_deg: 0.0, size: [0.2, 1.5]}, {x: 0.6, y: 0.7, yaw_deg: 0.0, size: [1.4, 0.2]}, {x: 0.6, y: 0.5, yaw_deg: 0.0,
      size: [0.2, 0.35]}]}
- {id: obj2, x: 0.8, y: -0.65, size: [0.2, 0.4]}
- {id: obj3, x: 0.9, y: -1.3, size: [0.5, 0.55]}
