"""Visuomotor control with SE3-Pose-Nets and SE3-Nets (thesis 3.4-3.5): the gradient
servo (pure torch), the networks as Drake systems, and the closed-loop benchmark."""
