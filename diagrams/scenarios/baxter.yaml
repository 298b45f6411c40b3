# Baxter on its pedestal, right arm driven by joint velocities, seen by an external RGB-D
# camera with the intrinsics of the thesis's data (640x480 halved to 320x240).
plant_config:
  time_step: 0.005
  discrete_contact_approximation: sap
directives:
- add_model:
    name: floor
    file: package://structdyn/scene/floor.sdf
- add_weld:
    parent: world
    child: floor::floor
- add_model:
    name: baxter
    file: package://structdyn/baxter/baxter.urdf
- add_weld:
    parent: world
    child: baxter::base
    X_PC:
      translation: [0, 0, 0.93]
initial_positions:
  # a typical neutral pose (rad)
  right_s0: 0.0
  right_s1: -0.55
  right_e0: 0.0
  right_e1: 0.75
  right_w0: 0.0
  right_w1: 1.26
  right_w2: 0.0
  left_s0: 0.0
  left_s1: -0.55
  left_e0: 0.0
  left_e1: 0.75
  left_w0: 0.0
  left_w1: 1.26
  left_w2: 0.0
default_gains: {kp: 3000.0, kd: 150.0}
gains:
  right_w0: {kp: 300.0, kd: 20.0}
  right_w1: {kp: 300.0, kd: 20.0}
  right_w2: {kp: 300.0, kd: 20.0}
  left_w0: {kp: 300.0, kd: 20.0}
  left_w1: {kp: 300.0, kd: 20.0}
  left_w2: {kp: 300.0, kd: 20.0}
  head_pan: {kp: 50.0, kd: 5.0}
driver:
  joints: [right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2]
  control_period: 0.005  # the plant's step: one target update per plant step
labelled_joints: [right_s0, right_s1, right_e0, right_e1, right_w0, right_w1, right_w2]
cameras:
  camera0:
    name: camera0
    width: 320
    height: 240
    focal: !FocalLength {x: 294.68, y: 294.68}
    center_x: 160.25
    center_y: 120.25
    clipping_near: 0.1
    clipping_far: 10.0
    z_near: 0.1
    z_far: 5.0
    fps: 30.0
    rgb: true
    depth: true
    label: true
    renderer_class: RenderEngineVtk
    # In front of the robot and above, looking down at (0.35, -0.55, 1.2) in the right
    # arm's workspace: the arm covers ~19% of the image at the neutral pose.
    X_PB:
      base_frame: world
      translation: [1.1, -0.1, 1.8]
      rotation: !Rpy {deg: [-124.45, 0.0, 120.96]}
