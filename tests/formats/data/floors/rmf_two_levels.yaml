levels:
  ground:
    vertices:
    - [0.0, 0.0, {name: g0, is_charger: true}]
    - [4.0, 0.0, {name: g1}]
    lanes:
    - [0, 1, {}]
    - [1, 0, {speed_limit: 0.5}]
  first:
    vertices:
    - [0.0, 0.0, {name: f0}]
    - [0.0, 3.0, {name: f1}]
    - [0.0, 6.0, {name: f2, is_parking_spot: true}]
    lanes:
    - [0, 1, {}]
    - [1, 2, {}]
    - [2, 0, {}]
