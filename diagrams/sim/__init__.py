"""The simulated robots and their sensors: scenarios, stations, cameras, drivers, exact
ground truth, Meshcat, and the metrics systems a run is judged by."""
