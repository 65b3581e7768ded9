building_name: test_factory
doors:
  door_a: {type: hinged, motion_range: 90}
lifts:
  lift_1:
    position: [10.0, 0.0, 0.0]
    dims: [2.0, 2.0]
    levels: [L1, L2]
levels:
  L1:
    vertices:
    - [0.0, 0.0, {name: charger_1, is_charger: true, is_parking_spot: false, is_holding_point: true, spawn_robot_name: tug1, spawn_robot_type: TinyRobot, merge_radius: 0.3}]
    - [5.0, 0.0, {name: '', is_holding_point: false}]
    - [10.0, 0.0, {name: lift_1_L1, lift: lift_1, lift_cabin: lift_1}]
    - [5.0, 6.0, {name: pick_a, dock_name: dock_a, workcell_name: cell_a}]
    - [0.0, 6.0, {name: pick_b}]
    - [10.0, 6.0]
    - [15.0, 6.0, {name: drop_c, is_parking_spot: true}]
    lanes:
    - [0, 1, {speed_limit: 0.5, orientation_constraint: forward, graph_idx: 0}]
    - [1, 0, {speed_limit: 0.5, orientation_constraint: forward, graph_idx: 0}]
    - [1, 2, {graph_idx: 0, speed_limit: 0.0}]
    - [2, 1, {graph_idx: 0, speed_limit: 0.0}]
    - [1, 3, {door_name: door_a, graph_idx: 0}]
    - [3, 1, {door_name: door_a, graph_idx: 0}]
    - [3, 4, {orientation_constraint: backward, graph_idx: 0}]
    - [4, 0, {graph_idx: 0}]
    - [0, 4, {graph_idx: 0, speed_limit: 0.25}]
    - [3, 5, {graph_idx: 0}]
    - [5, 3, {graph_idx: 0}]
    - [5, 6, {graph_idx: 0, dock_name: dock_c}]
    - [6, 2, {graph_idx: 0, is_bidirectional: false}]
    - [2, 5, {graph_idx: 0}]
    - [6, 6, {graph_idx: 0}]
    - [2, 2, {graph_idx: 0, demo_mock_floor_name: L2, demo_mock_lift_name: lift_1}]
  L2:
    vertices:
    - [10.0, 0.0, {name: lift_1_L2, lift: lift_1}]
    - [20.0, 0.0, {name: upstairs_pick}]
    - [20.0, 8.0, {name: upstairs_charger, is_charger: true}]
    lanes:
    - [0, 1, {graph_idx: 0, mock_lift_name: lift_1}]
    - [1, 0, {graph_idx: 0}]
    - [1, 2, {graph_idx: 0, speed_limit: 1.0}]
    - [2, 1, {graph_idx: 0, speed_limit: 1.0}]
    - [2, 0, {graph_idx: 0}]
