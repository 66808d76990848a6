# Multi Block: task 'multi_block' of the SeGMan paper's Table I.
# Geometry from the authors' scene file src/config/multi-block/multi-block.g (commit 9df9be4); schema in README.md, 'Scene files'.
name: multi_block
title: Multi Block
bounds: {x_min: -1.95, x_max: 1.95, y_min: -1.95, y_max: 1.95}
agent: {x: 0.0, y: 0.0, radius: 0.2}
goal_object: obj
goal:
  x: 0.9
  y: -1.5
  size: [0.2, 0.2]
relocatable: [obj1, obj3, obj4, obj5, obj6]
walls:
- {id: outwall_right, x: 0.0, y: -2.0, size: [4.1, 0.1]}
- {id: outwall_back, x: 2.0, y: 0.0, size: [0.1, 4.1]}
- {id: outwall_left, x: 0.0, y: 2.0, size: [4.1, 0.1]}
- {id: outwall_front, x: -2.0, y: 0.0, size: [0.1, 4.1]}
- {id: wall_h, x: 0.4, y: -1.0, size: [3.1, 0.1]}
objects:
- {id: obj, x: -1.2, y: 1.3, size: [0.3, 0.3]}
- {id: obj1, x: -1.4, y: -0.7, size: [1.0, 0.2]}
- {id: obj3, x: -1.4, y: 0.75, size: [0.4, 0.2]}
- {id: obj4, x: 0.9, y: 0.0, size: [0.2, 0.2]}
- {id: obj5, x: 1.4, y: 1.0, size: [0.2, 0.2]}
- {id: obj6, x: 0.0, y: 1.2, size: [0.5, 0.2]}
