# Maze Hard: task 'maze_hard' of the SeGMan paper's Table I.
# Geometry from the authors' scene file src/config/maze/maze.g (commit 9df9be4); schema in README.md, 'Scene files'.
name: maze_hard
title: Maze Hard
bounds: {x_min: -1.95, x_max: 1.95, y_min: -1.95, y_max: 1.95}
agent: {x: 0.0, y: 0.0, radius: 0.18}
goal_object: obj
goal:
  x: -1.5
  y: 1.5
  size: [0.2, 0.2]
relocatable: []
walls:
- {id: outwall_right, x: 0.0, y: -2.0, size: [4.1, 0.1]}
- {id: outwall_back, x: 2.0, y: 0.0, size: [0.1, 4.1]}
- {id: outwall_left, x: 0.0, y: 2.0, size: [4.1, 0.1]}
- {id: outwall_front, x: -2.0, y: 0.0, size: [0.1, 4.1]}
- {id: wall1_v, x: -1.0, y: 1.5, size: [0.1, 0.9]}
- {id: wall2_h, x: -0.5, y: 1.0, size: [0.9, 0.1]}
- {id: wall3_v, x: -1.0, y: 0.05, size: [0.1, 0.9]}
- {id: wall4_h, x: -0.5, y: 0.5, size: [0.9, 0.1]}
- {id: wall5_v, x: -1.45, y: 0.05, size: [0.1, 0.9]}
- {id: wall6_h, x: -1.7, y: 0.5, size: [0.5, 0.1]}
- {id: wall8_h, x: -1.75, y: 1.0, size: [0.5, 0.1]}
objects:
- {id: obj, x: 1.5, y: -0.5, size: [0.4, 0.3]}
