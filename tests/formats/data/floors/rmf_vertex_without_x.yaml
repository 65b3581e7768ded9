levels:
  L1:
    vertices:
    - [0.0, 0.0, {name: a}]
    - [null, 2.0, {name: b}]
    lanes:
    - [0, 1, {}]
