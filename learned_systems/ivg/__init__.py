"""Imagined Value Gradients and its baselines SVG(0) and MPO (thesis ch. 4): models
and losses (pure torch), the learning system, and the policy as a Drake system."""
