# PCG 2: task 'pcg_2' of the SeGMan paper's Table I.
# Geometry from the authors' scene file src/config/pcg-2/pcg-2.g (commit 9df9be4); schema in README.md, 'Scene files'.
name: pcg_2
title: PCG 2
bounds: {x_min: -1.95, x_max: 1.95, y_min: -1.95, y_max: 1.95}
agent: {x: -0.2, y: -0.2, radius: 0.17}
goal_object: obj
goal:
  x: -1.8
  y: -1.8
  size: [0.35, 0.35]
relocatable: [obj1]
walls:
- {id: outwall_right, x: 0.0, y: -2.0, size: [4.1, 0.1]}
- {id: outwall_back, x: 2.0, y: 0.0, size: [0.1, 4.1]}
- {id: outwall_left, x: 0.0, y: 2.0, size: [4.1, 0.1]}
- {id: outwall_front, x: -2.0, y: 0.0, size: [0.1, 4.1]}
- {id: block_1_5, x: -1.8, y: -0.2, size: [0.4, 0.4]}
- {id: block_2_7, x: -1.4, y: 0.6, size: [0.4, 0.4]}
- {id: block_2_10, x: -1.4, y: 1.8, size: [0.4, 0.4]}
- {id: block_3_1, x: -1.0, y: -1.8, size: [0.4, 0.4]}
- {id: block_3_6, x: -1.0, y: 0.2, size: [0.4, 0.4]}
- {id: block_4_3, x: -0.6, y: -1.0, size: [0.4, 0.4]}
- {id: block_4_5, x: -0.6, y: -0.2, size: [0.4, 0.4]}
- {id: block_5_7, x: -0.2, y: 0.6, size: [0.4, 0.4]}
- {id: block_6_5, x: 0.2, y: -0.2, size: [0.4, 0.4]}
- {id: block_9_3, x: 1.4, y: -1.0, size: [0.4, 0.4]}
objects:
- {id: obj, x: 0.2, y: 0.6, size: [0.2, 0.2]}
- {id: obj1, x: 0.6, y: 0.2, size: [0.2, 0.2]}
