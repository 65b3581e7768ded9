building_name: nowhere
graph:
  vertices: []
