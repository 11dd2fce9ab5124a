# Scripted flight through the office world for the mapping demo: [x, y, z, yaw] waypoints (m, rad).
waypoints:
  - [1.0, 1.0, 1.2, 0.0]
  - [1.0, 1.0, 1.2, 3.1]
  - [1.0, 3.0, 1.2, 1.57]
  - [3.0, 3.0, 1.4, 0.0]
  - [5.5, 3.0, 1.4, 0.0]
  - [5.5, 1.5, 1.4, -1.57]
  - [5.5, 1.5, 1.4, 3.1]
  - [4.0, 3.2, 1.4, 1.57]
  - [1.5, 3.2, 1.2, 3.1]
