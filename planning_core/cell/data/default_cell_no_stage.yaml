# The built-in default cell (planning_core.cell.default_cell(False)), as an editable template.
# Cell frame: origin on the rotary-stage axis at the stage top, +z up. Metres, radians, seconds.
# Poses: xyz + rpy (fixed-axis roll-pitch-yaw). Load with planning_core.cell.load_cell(path).
# Regenerate after changing defaults.py: python scripts/regen_cell_templates.py (a test checks they agree).
# null: the planner centres each product on the stage axis, lowest point on the stage top;
# give a pose (assembly frame -> stage top) to place it yourself
schema_version: 1
name: default-no-stage
arms:
- name: kr16_a
  urdf: builtin:kuka_kr16
  base_link: null
  tip_link: null
  base_pose:
    xyz: [-0.95, 0.0, -0.75]
    rpy: [0.0, 0.0, 0.0]
  tools: [a_gripper, a_suction, a_driver, a_compact_driver, a_angle_driver]
  initial_tool: a_gripper
  home_q: [0.0, -2.4, 2.3, 0.0, 1.65, 0.0]
  joint_speed_rad_s: null
  joint_accel_rad_s2: null
  speed_scale: 0.5
  own_side_m: null
  tool_station:
    pose:
      xyz: [-0.6, -0.7, -0.3]
      rpy: [3.141592653589793, 0.0, 0.0]
    change_time_s: 8.0
  dropoff:
    xyz: [-0.6, 0.7, -0.2]
    rpy: [3.141592653589793, 0.0, 0.0]
- name: kr16_b
  urdf: builtin:kuka_kr16
  base_link: null
  tip_link: null
  base_pose:
    xyz: [0.95, 0.0, -0.75]
    rpy: [0.0, 0.0, 3.141592653589793]
  tools: [b_gripper, b_suction, b_driver, b_compact_driver, b_angle_driver]
  initial_tool: b_gripper
  home_q: [0.0, -2.4, 2.3, 0.0, 1.65, 0.0]
  joint_speed_rad_s: null
  joint_accel_rad_s2: null
  speed_scale: 0.5
  own_side_m: null
  tool_station:
    pose:
      xyz: [0.6, 0.7, -0.3]
      rpy: [3.141592653589793, 0.0, 0.0]
    change_time_s: 8.0
  dropoff:
    xyz: [0.6, -0.7, -0.2]
    rpy: [3.141592653589793, 0.0, 0.0]
tools:
- name: a_gripper
  kind: gripper
  tcp:
    xyz: [0.0, 0.0, 0.18]
    rpy: [0.0, 0.0, 0.0]
  geometry: {radius_m: 0.045, length_m: 0.14, tip_radius_m: null, tip_length_m: 0.0, angle_head: null}
  operation_time_s: 1.5
  max_opening_m: 0.085
  min_opening_m: 0.002
  payload_kg: 5.0
  library: null
- name: a_suction
  kind: suction
  tcp:
    xyz: [0.0, 0.0, 0.16]
    rpy: [0.0, 0.0, 0.0]
  geometry: {radius_m: 0.03, length_m: 0.15, tip_radius_m: null, tip_length_m: 0.0, angle_head: null}
  operation_time_s: 1.0
  max_opening_m: 0.04
  min_opening_m: 0.0
  payload_kg: 2.0
  library: null
- name: a_driver
  kind: driver
  tcp:
    xyz: [0.0, 0.0, 0.22]
    rpy: [0.0, 0.0, 0.0]
  geometry: {radius_m: 0.025, length_m: 0.14, tip_radius_m: 0.0175, tip_length_m: 0.08, angle_head: null}
  operation_time_s: 4.0
  max_opening_m: 0.03
  min_opening_m: 0.002
  payload_kg: 1.0
  library:
    bits:
    - {name: PH1, drive: phillips, head_min_m: 0.0025, head_max_m: 0.006, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH2, drive: phillips, head_min_m: 0.006, head_max_m: 0.0105, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH3, drive: phillips, head_min_m: 0.0105, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H1.5, drive: hex, head_min_m: 0.0025, head_max_m: 0.0042, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2, drive: hex, head_min_m: 0.0042, head_max_m: 0.005, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2.5, drive: hex, head_min_m: 0.005, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H3, drive: hex, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H4, drive: hex, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H5, drive: hex, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H6, drive: hex, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T10, drive: torx, head_min_m: 0.0025, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T20, drive: torx, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T25, drive: torx, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T30, drive: torx, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T40, drive: torx, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    sockets:
    - {name: 4 mm, head_min_m: 0.0, head_max_m: 0.0047, outer_radius_m: 0.00385, length_m: 0.05, deep: true}
    - {name: 5.5 mm, head_min_m: 0.0047, head_max_m: 0.0064, outer_radius_m: 0.0047, length_m: 0.05, deep: true}
    - {name: 7 mm, head_min_m: 0.0064, head_max_m: 0.0081, outer_radius_m: 0.00555, length_m: 0.05, deep: true}
    - {name: 8 mm, head_min_m: 0.0081, head_max_m: 0.0093, outer_radius_m: 0.00615, length_m: 0.05, deep: true}
    - {name: 10 mm, head_min_m: 0.0093, head_max_m: 0.0116, outer_radius_m: 0.0078, length_m: 0.063, deep: true}
    - {name: 13 mm, head_min_m: 0.0116, head_max_m: 0.0151, outer_radius_m: 0.00955, length_m: 0.063,
      deep: true}
    - {name: 17 mm, head_min_m: 0.0151, head_max_m: 0.0197, outer_radius_m: 0.01235, length_m: 0.063,
      deep: true}
    - {name: 19 mm, head_min_m: 0.0197, head_max_m: 0.022, outer_radius_m: 0.0135, length_m: 0.063, deep: true}
    - {name: 24 mm, head_min_m: 0.022, head_max_m: 0.0278, outer_radius_m: 0.0169, length_m: 0.078, deep: true}
    - {name: 30 mm, head_min_m: 0.0278, head_max_m: 0.0347, outer_radius_m: 0.02085, length_m: 0.078,
      deep: true}
    - {name: 36 mm, head_min_m: 0.0347, head_max_m: 0.0416, outer_radius_m: 0.0243, length_m: 0.078, deep: true}
    - {name: 40 mm, head_min_m: 0.0416, head_max_m: 0.046, outer_radius_m: 0.0265, length_m: 0.078, deep: true}
    extensions:
    - {name: no extension, length_m: 0.0, radius_m: 0.005, extra_time_s: 0.0}
    - {name: 75 mm extension, length_m: 0.075, radius_m: 0.005, extra_time_s: 0.5}
    - {name: 150 mm extension, length_m: 0.15, radius_m: 0.005, extra_time_s: 1.0}
    change_time_s: 3.0
- name: a_compact_driver
  kind: driver
  tcp:
    xyz: [0.0, 0.0, 0.14]
    rpy: [0.0, 0.0, 0.0]
  geometry: {radius_m: 0.02, length_m: 0.09, tip_radius_m: null, tip_length_m: 0.0, angle_head: null}
  operation_time_s: 5.0
  max_opening_m: 0.012
  min_opening_m: 0.002
  payload_kg: 0.5
  library:
    bits:
    - {name: PH1, drive: phillips, head_min_m: 0.0025, head_max_m: 0.006, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH2, drive: phillips, head_min_m: 0.006, head_max_m: 0.0105, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH3, drive: phillips, head_min_m: 0.0105, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H1.5, drive: hex, head_min_m: 0.0025, head_max_m: 0.0042, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2, drive: hex, head_min_m: 0.0042, head_max_m: 0.005, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2.5, drive: hex, head_min_m: 0.005, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H3, drive: hex, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H4, drive: hex, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H5, drive: hex, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H6, drive: hex, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T10, drive: torx, head_min_m: 0.0025, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T20, drive: torx, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T25, drive: torx, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T30, drive: torx, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T40, drive: torx, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    sockets: []
    extensions:
    - {name: no extension, length_m: 0.0, radius_m: 0.005, extra_time_s: 0.0}
    change_time_s: 3.0
- name: a_angle_driver
  kind: driver
  tcp:
    xyz: [0.042499999999999996, 0.0, 0.24]
    rpy: [0.0, 1.5707963267948966, 0.0]
  geometry:
    radius_m: 0.02
    length_m: 0.22
    tip_radius_m: null
    tip_length_m: 0.0
    angle_head: {radius_m: 0.0125, length_m: 0.04}
  operation_time_s: 5.0
  max_opening_m: 0.012
  min_opening_m: 0.002
  payload_kg: 0.5
  library:
    bits:
    - {name: PH1, drive: phillips, head_min_m: 0.0025, head_max_m: 0.006, tip_radius_m: 0.0025, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH2, drive: phillips, head_min_m: 0.006, head_max_m: 0.0105, tip_radius_m: 0.003, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH3, drive: phillips, head_min_m: 0.0105, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H1.5, drive: hex, head_min_m: 0.0025, head_max_m: 0.0042, tip_radius_m: 0.0025, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2, drive: hex, head_min_m: 0.0042, head_max_m: 0.005, tip_radius_m: 0.0025, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2.5, drive: hex, head_min_m: 0.005, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H3, drive: hex, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H4, drive: hex, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H5, drive: hex, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H6, drive: hex, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T10, drive: torx, head_min_m: 0.0025, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T20, drive: torx, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T25, drive: torx, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T30, drive: torx, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T40, drive: torx, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    sockets: []
    extensions:
    - {name: no extension, length_m: 0.0, radius_m: 0.005, extra_time_s: 0.0}
    change_time_s: 3.0
- name: b_gripper
  kind: gripper
  tcp:
    xyz: [0.0, 0.0, 0.18]
    rpy: [0.0, 0.0, 0.0]
  geometry: {radius_m: 0.045, length_m: 0.14, tip_radius_m: null, tip_length_m: 0.0, angle_head: null}
  operation_time_s: 1.5
  max_opening_m: 0.085
  min_opening_m: 0.002
  payload_kg: 5.0
  library: null
- name: b_suction
  kind: suction
  tcp:
    xyz: [0.0, 0.0, 0.16]
    rpy: [0.0, 0.0, 0.0]
  geometry: {radius_m: 0.03, length_m: 0.15, tip_radius_m: null, tip_length_m: 0.0, angle_head: null}
  operation_time_s: 1.0
  max_opening_m: 0.04
  min_opening_m: 0.0
  payload_kg: 2.0
  library: null
- name: b_driver
  kind: driver
  tcp:
    xyz: [0.0, 0.0, 0.22]
    rpy: [0.0, 0.0, 0.0]
  geometry: {radius_m: 0.025, length_m: 0.14, tip_radius_m: 0.0175, tip_length_m: 0.08, angle_head: null}
  operation_time_s: 4.0
  max_opening_m: 0.03
  min_opening_m: 0.002
  payload_kg: 1.0
  library:
    bits:
    - {name: PH1, drive: phillips, head_min_m: 0.0025, head_max_m: 0.006, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH2, drive: phillips, head_min_m: 0.006, head_max_m: 0.0105, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH3, drive: phillips, head_min_m: 0.0105, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H1.5, drive: hex, head_min_m: 0.0025, head_max_m: 0.0042, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2, drive: hex, head_min_m: 0.0042, head_max_m: 0.005, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2.5, drive: hex, head_min_m: 0.005, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H3, drive: hex, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H4, drive: hex, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H5, drive: hex, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H6, drive: hex, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T10, drive: torx, head_min_m: 0.0025, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T20, drive: torx, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T25, drive: torx, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T30, drive: torx, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T40, drive: torx, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    sockets:
    - {name: 4 mm, head_min_m: 0.0, head_max_m: 0.0047, outer_radius_m: 0.00385, length_m: 0.05, deep: true}
    - {name: 5.5 mm, head_min_m: 0.0047, head_max_m: 0.0064, outer_radius_m: 0.0047, length_m: 0.05, deep: true}
    - {name: 7 mm, head_min_m: 0.0064, head_max_m: 0.0081, outer_radius_m: 0.00555, length_m: 0.05, deep: true}
    - {name: 8 mm, head_min_m: 0.0081, head_max_m: 0.0093, outer_radius_m: 0.00615, length_m: 0.05, deep: true}
    - {name: 10 mm, head_min_m: 0.0093, head_max_m: 0.0116, outer_radius_m: 0.0078, length_m: 0.063, deep: true}
    - {name: 13 mm, head_min_m: 0.0116, head_max_m: 0.0151, outer_radius_m: 0.00955, length_m: 0.063,
      deep: true}
    - {name: 17 mm, head_min_m: 0.0151, head_max_m: 0.0197, outer_radius_m: 0.01235, length_m: 0.063,
      deep: true}
    - {name: 19 mm, head_min_m: 0.0197, head_max_m: 0.022, outer_radius_m: 0.0135, length_m: 0.063, deep: true}
    - {name: 24 mm, head_min_m: 0.022, head_max_m: 0.0278, outer_radius_m: 0.0169, length_m: 0.078, deep: true}
    - {name: 30 mm, head_min_m: 0.0278, head_max_m: 0.0347, outer_radius_m: 0.02085, length_m: 0.078,
      deep: true}
    - {name: 36 mm, head_min_m: 0.0347, head_max_m: 0.0416, outer_radius_m: 0.0243, length_m: 0.078, deep: true}
    - {name: 40 mm, head_min_m: 0.0416, head_max_m: 0.046, outer_radius_m: 0.0265, length_m: 0.078, deep: true}
    extensions:
    - {name: no extension, length_m: 0.0, radius_m: 0.005, extra_time_s: 0.0}
    - {name: 75 mm extension, length_m: 0.075, radius_m: 0.005, extra_time_s: 0.5}
    - {name: 150 mm extension, length_m: 0.15, radius_m: 0.005, extra_time_s: 1.0}
    change_time_s: 3.0
- name: b_compact_driver
  kind: driver
  tcp:
    xyz: [0.0, 0.0, 0.14]
    rpy: [0.0, 0.0, 0.0]
  geometry: {radius_m: 0.02, length_m: 0.09, tip_radius_m: null, tip_length_m: 0.0, angle_head: null}
  operation_time_s: 5.0
  max_opening_m: 0.012
  min_opening_m: 0.002
  payload_kg: 0.5
  library:
    bits:
    - {name: PH1, drive: phillips, head_min_m: 0.0025, head_max_m: 0.006, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH2, drive: phillips, head_min_m: 0.006, head_max_m: 0.0105, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH3, drive: phillips, head_min_m: 0.0105, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H1.5, drive: hex, head_min_m: 0.0025, head_max_m: 0.0042, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2, drive: hex, head_min_m: 0.0042, head_max_m: 0.005, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2.5, drive: hex, head_min_m: 0.005, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H3, drive: hex, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H4, drive: hex, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H5, drive: hex, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H6, drive: hex, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T10, drive: torx, head_min_m: 0.0025, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T20, drive: torx, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T25, drive: torx, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T30, drive: torx, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T40, drive: torx, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.05,
      point_length_m: 0.008, point_radius_m: null}
    sockets: []
    extensions:
    - {name: no extension, length_m: 0.0, radius_m: 0.005, extra_time_s: 0.0}
    change_time_s: 3.0
- name: b_angle_driver
  kind: driver
  tcp:
    xyz: [0.042499999999999996, 0.0, 0.24]
    rpy: [0.0, 1.5707963267948966, 0.0]
  geometry:
    radius_m: 0.02
    length_m: 0.22
    tip_radius_m: null
    tip_length_m: 0.0
    angle_head: {radius_m: 0.0125, length_m: 0.04}
  operation_time_s: 5.0
  max_opening_m: 0.012
  min_opening_m: 0.002
  payload_kg: 0.5
  library:
    bits:
    - {name: PH1, drive: phillips, head_min_m: 0.0025, head_max_m: 0.006, tip_radius_m: 0.0025, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH2, drive: phillips, head_min_m: 0.006, head_max_m: 0.0105, tip_radius_m: 0.003, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: PH3, drive: phillips, head_min_m: 0.0105, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H1.5, drive: hex, head_min_m: 0.0025, head_max_m: 0.0042, tip_radius_m: 0.0025, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2, drive: hex, head_min_m: 0.0042, head_max_m: 0.005, tip_radius_m: 0.0025, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H2.5, drive: hex, head_min_m: 0.005, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H3, drive: hex, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H4, drive: hex, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H5, drive: hex, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: H6, drive: hex, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T10, drive: torx, head_min_m: 0.0025, head_max_m: 0.0062, tip_radius_m: 0.0025, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T20, drive: torx, head_min_m: 0.0062, head_max_m: 0.008, tip_radius_m: 0.003, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T25, drive: torx, head_min_m: 0.008, head_max_m: 0.0098, tip_radius_m: 0.003, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T30, drive: torx, head_min_m: 0.0098, head_max_m: 0.012, tip_radius_m: 0.004, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    - {name: T40, drive: torx, head_min_m: 0.012, head_max_m: 0.02, tip_radius_m: 0.004, length_m: 0.03,
      point_length_m: 0.008, point_radius_m: null}
    sockets: []
    extensions:
    - {name: no extension, length_m: 0.0, radius_m: 0.005, extra_time_s: 0.0}
    change_time_s: 3.0
stage:
  enabled: false
  axis: [0.0, 0.0, 1.0]
  allowed_angles_rad: [0.0]
  pose_adjust_time_s: 2.0
  max_offset_m: 0.0
  radius_m: 0.3
  height_m: 0.1
  fixture_height_m: 0.08
  fixture_radius_m: null
  inspect_when_fixed: true
cameras:
- name: top
  pose:
    xyz: [0.0, 0.0, 1.4]
    rpy: [3.141592653589793, 0.0, 0.0]
  fov_rad: 1.0471975511965976
  facing_tolerance_rad: 0.5235987755982988
- name: side
  pose:
    xyz: [0.0, -1.2, 0.25]
    rpy: [-1.5707963267948966, 0.0, 0.0]
  fov_rad: 1.0471975511965976
  facing_tolerance_rad: 0.5235987755982988
- name: side_b
  pose:
    xyz: [0.0, 1.2, 0.25]
    rpy: [1.5707963267948966, 0.0, 0.0]
  fov_rad: 1.0471975511965976
  facing_tolerance_rad: 0.5235987755982988
refixture:
  operator: true
  robot: false  # true: the two arms flip the product with their grippers when the flip plans
  operator_time_s: 45.0
  orientations: [upright, flipped, on_+x, on_-x, on_+y, on_-y]
product_pose: null
