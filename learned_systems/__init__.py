"""torch side of structdyn, one sub-package per thesis system: `flow` (SE3-Nets,
SE3-Pose-Nets and flow baselines), `visuomotor` (servoing with them), `dynamics`
(Dynamics-Nets and MPPI on the cart-pole) and `ivg` (Imagined Value Gradients, SVG(0),
MPO), with `common` (SE(3) math, checkpoints) shared. The networks, losses and control
math load no Drake; the modules that wrap them as Drake systems import pydrake before
torch, as the Drake docs advise."""
