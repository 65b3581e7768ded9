levels:
  L1:
    vertices:
    - [0.0, 0.0, {name: a}]
    - [3.0, 0.0, {name: b}]
    lanes:
    - [0, 1, {speed_limit: fast}]
