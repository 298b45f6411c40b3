"""torch side of structdyn: SE(3) math, networks, losses, data sets and the LeafSystems
that wrap networks. The pure-torch modules (se3, networks, losses, servo, mppi, ivg)
load no Drake; the systems import pydrake before torch, as the Drake docs advise."""
