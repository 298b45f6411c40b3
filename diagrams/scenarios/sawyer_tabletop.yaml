# Sawyer with a Robotiq 2F-85-like gripper on a stand beside a table with 5 cm red and
# blue cubes (the Imagined Value Gradients set-up), seen by two 64x64 RGB cameras at the
# front-left and front-right, both looking at (0.62, 0, 0.8) over the work area. The arm is
# driven here by joint velocities; diagrams.tabletop.scene adds end-effector actions through
# differential IK.
plant_config:
  time_step: 0.002
  discrete_contact_approximation: sap
  contact_model: hydroelastic_with_fallback
directives:
- add_model:
    name: floor
    file: package://structdyn/scene/floor.sdf
- add_weld: {parent: world, child: floor::floor}
- add_model:
    name: stand
    file: package://structdyn/scene/stand.sdf
- add_weld: {parent: world, child: stand::stand}
- add_model:
    name: table
    file: package://structdyn/scene/table.sdf
- add_weld:
    parent: world
    child: table::table
    X_PC: {translation: [0.7, 0.0, 0.0]}
- add_model:
    name: sawyer
    file: package://structdyn/sawyer/sawyer.urdf
- add_weld:
    parent: world
    child: sawyer::base
    X_PC: {translation: [0.0, 0.0, 0.75]}
- add_model:
    name: gripper
    file: package://structdyn/robotiq_2f85/robotiq_2f85.urdf
- add_weld: {parent: sawyer::right_hand, child: gripper::robotiq_base}
- add_model:
    name: red_cube
    file: package://structdyn/objects/red_cube.sdf
    default_free_body_pose:
      red_cube: {translation: [0.55, 0.1, 0.775]}
- add_model:
    name: blue_cube
    file: package://structdyn/objects/blue_cube.sdf
    default_free_body_pose:
      blue_cube: {translation: [0.55, -0.1, 0.775]}
initial_positions:
  # robosuite's Sawyer home pose (rad); gripper open (m per finger)
  right_j0: 0.0
  right_j1: -1.18
  right_j2: 0.0
  right_j3: 2.18
  right_j4: 0.0
  right_j5: 0.57
  right_j6: -1.57
  left_finger_joint: 0.0425
  right_finger_joint: 0.0425
default_gains: {kp: 1000.0, kd: 60.0}
gains:
  right_j4: {kp: 200.0, kd: 10.0}
  right_j5: {kp: 200.0, kd: 10.0}
  right_j6: {kp: 100.0, kd: 5.0}
  left_finger_joint: {kp: 500.0, kd: 10.0}
  right_finger_joint: {kp: 500.0, kd: 10.0}
driver:
  joints: [right_j0, right_j1, right_j2, right_j3, right_j4, right_j5, right_j6]
  control_period: 0.01
labelled_joints: [right_j0, right_j1, right_j2, right_j3, right_j4, right_j5, right_j6]
cameras:
  camera_left:
    name: camera_left
    width: 64
    height: 64
    focal: !FovDegrees {y: 45.0}
    fps: 20.0
    rgb: true
    depth: true
    label: true
    renderer_class: RenderEngineVtk
    X_PB:
      base_frame: world
      translation: [1.3, 0.5, 1.25]
      rotation: !Rpy {deg: [-118.06, 0.0, 126.33]}
  camera_right:
    name: camera_right
    width: 64
    height: 64
    focal: !FovDegrees {y: 45.0}
    fps: 20.0
    rgb: true
    depth: true
    label: true
    renderer_class: RenderEngineVtk
    X_PB:
      base_frame: world
      translation: [1.3, -0.5, 1.25]
      rotation: !Rpy {deg: [-118.06, 0.0, 53.67]}
