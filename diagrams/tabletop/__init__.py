"""The Sawyer tabletop of Imagined Value Gradients (thesis ch. 4): scene, tasks,
rewards, the episodic environment, its gymnasium adapter and scripted policies."""
