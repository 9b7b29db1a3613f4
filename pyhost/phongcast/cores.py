"""How many threads a process renders on: every core, or the share PHONGCAST_THREADS gives it.

A frame's stages run on threads: the tracing, sample and shadow bands, the refine test of
adaptive sampling, PoCL's kernel threads, OpenEXR's and the PNG preview's encoders
(Embree's BVH build keeps its own pool: told fewer threads, it spins; docs/cluster.md). One
process alone renders on every core (os.cpu_count()). Where several processes share a
machine's cores (the workers of a LocalCluster, or several `dask worker` processes on one
host), PHONGCAST_THREADS gives each its share before it starts: two workers on two cores
then run one thread each, rather than two each, four threads on two cores that preempt one
another (docs/cluster.md). The count changes no pixel.
"""

from __future__ import annotations

import os

from .errors import SceneError

ENVIRONMENT = "PHONGCAST_THREADS"


def cores() -> int:
    """The threads this process's parallel work runs on: PHONGCAST_THREADS when it is set
    (a whole number, at least 1), else every core."""
    value = os.environ.get(ENVIRONMENT, "").strip()
    if not value:
        return os.cpu_count() or 1
    try:
        count = int(value)
    except ValueError:
        count = 0
    if count < 1:
        raise SceneError(None, ENVIRONMENT, f"must be a whole number of threads, at least 1, "
                                            f"not {value!r}")
    return count


def limited() -> bool:
    """Whether PHONGCAST_THREADS sets the count: PoCL, which starts its own threads, is then
    told it; otherwise it keeps its own default, every core."""
    return bool(os.environ.get(ENVIRONMENT, "").strip())
