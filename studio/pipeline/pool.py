"""Where a stage's frames run: :class:`FramePool`, local forked workers or a Dask cluster.

Locally only the hull stage forks (:mod:`studio.pipeline.parallel`): the CNN is 17 ms a frame,
torch and Blender are not safe to fork, and a Cycles render already uses every core. On a
cluster (:mod:`studio.pipeline.cluster`, ``--scheduler``) every per-frame stage maps over it.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

from studio.pipeline.cluster import cluster_size, map_on_cluster
from studio.pipeline.parallel import cpu_workers, map_frames


@dataclass
class FramePool:
    """Where a stage's frames run. Attributes: workers: local processes for the forking stages
    (0: one per CPU core); client: a ``dask.distributed.Client``, whose cluster then runs every
    per-frame stage instead (None: local)."""

    workers: int = 0
    client: Any = None

    def size(self, n_items: int, forks: bool = True) -> int:
        """How many processes ``n_items`` frames of a stage run in (``forks``: whether it forks locally)."""
        if self.client is not None:
            return max(1, min(cluster_size(self.client), n_items))
        return cpu_workers(n_items, self.workers) if forks else 1

    def map(self, fn: Callable, items: Iterable[int], args: tuple = (), forks: bool = True) -> Iterator[tuple[int, Any]]:
        """``(item, fn(item, *args))`` for every item, in completion order: on the cluster; else in
        forked workers (``forks``) or here, in order. On a cluster ``fn`` and ``args`` must pickle."""
        if self.client is not None:
            return map_on_cluster(self.client, fn, items, args)
        return map_frames(fn, items, args, self.workers if forks else 1)
