"""Everything Drake in structdyn: scenarios, stations, sensors, drivers and Meshcat.

This package never imports torch or `learned_systems`.
"""

__version__ = "0.1.0"
