"""Ray, the engine that runs work past one process: IVG's actors
(`learned_systems.ivg.actors`) and data generation's workers (`diagrams.data.generation`).

Nothing here starts Ray on import; the single-process paths (`--actors 0`,
`--workers 1`) never import it. `connect(None, n)` starts a local Ray on this machine,
`connect("auto")` or `connect("HOST:PORT")` joins a running cluster (`ray start --head`
on one node, `ray start --address HOST:PORT` on the others, each with this repository
installed at the same version: README, "Past one machine").
"""

from __future__ import annotations

import logging
import os
import socket

RAY_ADDRESS_HELP = (
    "Ray cluster to run on: auto (the one `ray start` runs on this node) or HOST:PORT; "
    "without it a local Ray starts on this machine."
)

CONNECT_TIMEOUT_S = 5.0
"""s to wait for a cluster's head to answer before giving up (Ray itself waits minutes)."""


class ClusterError(RuntimeError):
    """A Ray cluster that cannot be joined, or that is too small for the work."""


def connect(address: str | None = None, cpus_needed: int = 1) -> None:
    """Starts or joins Ray once per process (a second call does nothing). A local Ray
    gets max(cores, `cpus_needed`) CPUs, so that as many single-CPU actors as asked for
    run even on a smaller machine, as processes would; a cluster with fewer CPUs than
    `cpus_needed` is refused (ClusterError) rather than left waiting."""
    if address not in (None, "auto"):
        host, _, port = address.rpartition(":")
        try:
            socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT_S).close()
        except (OSError, ValueError) as error:
            raise ClusterError(
                f"no Ray cluster answers at {address!r} (HOST:PORT, or auto): {error}"
            ) from error
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    import ray

    if ray.is_initialized():
        return
    quiet = {"logging_level": logging.WARNING, "include_dashboard": False}
    if address is None:
        ray.init(num_cpus=max(os.cpu_count() or 1, cpus_needed), **quiet)
        return
    try:
        ray.init(address=address, **quiet)
    except ConnectionError as error:
        raise ClusterError(f"cannot join the Ray cluster at {address}: {error}") from error
    cpus = ray.cluster_resources().get("CPU", 0)
    if cpus < cpus_needed:
        ray.shutdown()
        raise ClusterError(
            f"the Ray cluster at {address} has {cpus:g} CPUs; {cpus_needed} workers need "
            f"{cpus_needed}: add nodes or ask for fewer"
        )
