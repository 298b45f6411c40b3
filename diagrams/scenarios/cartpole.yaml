# Drake's cart-pole (10 kg cart on a frictionless slider along world x, a 1 kg point mass
# 0.5 m from the pin; the pole hangs down at PolePin = 0 and stands up at pi), pushed by a
# force on the cart, simulated at the thesis's 0.02 s step, seen from the side by an RGB-D
# camera (thesis: 320x240; 80x60 here for the CPU). A wall behind it gives the depth
# image a background.
plant_config:
  time_step: 0.02
  discrete_contact_approximation: sap
directives:
- add_model:
    name: cartpole
    file: package://structdyn/cartpole/cart_pole.sdf
- add_model:
    name: backdrop
    file: package://structdyn/scene/backdrop.sdf
- add_weld:
    parent: world
    child: backdrop::backdrop
    X_PC: {translation: [0.0, 0.6, 0.0]}
force_joints: [CartSlider]
labelled_joints: [CartSlider, PolePin]
cameras:
  camera0:
    name: camera0
    width: 80
    height: 60
    focal: !FovDegrees {y: 50.0}
    fps: 50.0
    rgb: true
    depth: true
    label: true
    renderer_class: RenderEngineVtk
    # 1.5 m in front of the rail (world -y), looking along +y at the pin's height: the
    # image spans x = +-0.93 m, z = +-0.70 m at the rail (the cart stays in view for
    # cart x within +-0.68 m)
    X_PB:
      base_frame: world
      translation: [0.0, -1.5, 0.0]
      rotation: !Rpy {deg: [-90.0, 0.0, 0.0]}
