frame: map
switch_radius: 0.25
waypoints:
  - {x: 0.0, y: 4.0, d: 1.0}
  - {x: 0.0, y: 8.0, d: [1.0, 1.0]}
  - {x: -6.0, y: 8.0, d: [1.0, 1.0]}
  - {x: -6.0, y: 12.0, d: 1.0}
