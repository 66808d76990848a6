# Wall Easy: task 'wall_easy' of the SeGMan paper's Table I.
# Geometry from the authors' scene file src/config/wall-easy/wall-easy.g (commit 9df9be4); schema in README.md, 'Scene files'.
name: wall_easy
title: Wall Easy
bounds: {x_min: -1.95, x_max: 1.95, y_min: -1.95, y_max: 1.95}
agent: {x: 0.0, y: 0.0, radius: 0.2}
goal_object: obj
goal:
  x: -1.2
  y: 1.3
  size: [0.2, 0.2]
relocatable: []
walls:
- {id: outwall_right, x: 0.0, y: -2.0, size: [4.1, 0.1]}
- {id: outwall_back, x: 2.0, y: 0.0, size: [0.1, 4.1]}
- {id: outwall_left, x: 0.0, y: 2.0, size: [4.1, 0.1]}
- {id: outwall_front, x: -2.0, y: 0.0, size: [0.1, 4.1]}
- {id: wall2_h, x: -0.14, y: -1.2, size: [2.7, 0.1]}
- {id: wall8_h, x: -1.45, y: 1.0, size: [1.0, 0.1]}
objects:
- {id: obj, x: -0.9, y: -1.5, size: [0.3, 0.3]}
