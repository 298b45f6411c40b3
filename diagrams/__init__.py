"""Everything Drake in structdyn, one sub-package per concern: `sim` (scenarios, stations,
sensors, drivers, Meshcat), `logs` (MCAP), `data` (data sets), `cartpole` and `tabletop`.

This package never imports torch or `learned_systems`.
"""

__version__ = "0.1.0"
