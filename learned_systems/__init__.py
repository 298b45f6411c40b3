"""torch side of structdyn: SE(3) math, networks, losses, data sets and the LeafSystems
that wrap networks. Import pydrake before torch (pydrake is imported here first)."""

import pydrake  # noqa: F401  (the Drake docs advise importing pydrake before torch)
