# Four Blocks: task 'four_blocks' of the SeGMan paper's Table I.
# Geometry from the authors' scene file src/config/four-blocks/four-blocks.g (commit 9df9be4); schema in README.md, 'Scene files'.
name: four_blocks
title: Four Blocks
bounds: {x_min: -1.95, x_max: 1.95, y_min: -1.95, y_max: 1.95}
agent: {x: -1.3, y: -1.3, radius: 0.2}
goal_object: obj
goal:
  x: 1.6
  y: -0.5
  size: [0.2, 0.2]
relocatable: [obj1, obj2, obj3, obj4]
walls:
- {id: outwall_right, x: 0.0, y: -2.0, size: [4.1, 0.1]}
- {id: outwall_back, x: 2.0, y: 0.0, size: [0.1, 4.1]}
- {id: outwall_left, x: 0.0, y: 2.0, size: [4.1, 0.1]}
- {id: outwall_front, x: -2.0, y: 0.0, size: [0.1, 4.1]}
- {id: wall2_h, x: 1.0, y: -0.75, size: [0.1, 2.5]}
objects:
- {id: obj, x: -1.5, y: 1.5, size: [0.3, 0.3]}
- {id: obj1, x: -1.2, y: -0.3, size: [1.0, 0.2]}
- {id: obj2, x: -0.75, y: -1.2, size: [0.2, 1.0]}
- {id: obj3, x: -0.5, y: -1.4, size: [0.2, 1.0]}
- {id: obj4, x: -1.4, y: -0.75, size: [1.0, 0.2]}
