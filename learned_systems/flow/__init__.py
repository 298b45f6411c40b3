"""SE3-Nets, SE3-Pose-Nets and the flow baselines (thesis ch. 2-3): networks, losses,
data sets, training and evaluation. Pure torch."""
