"""The analysis on a Dask cluster (the ``dask`` extra: ``pip install 'vfxmodal[dask]'``).

The plate is split into frame chunks (:data:`vfxmodal.analysis.CHUNK_FRAMES`); each task is
:func:`vfxmodal.analysis.field_chunk`, which opens the plate from its path (shared storage),
rebuilds the estimator and the filter from the plate's first frame, and returns that chunk's
filtered displacements on the spectral grid. The client writes them into the one volume the
single-process pass would have filled, so the spectra, the picks and the mode file are the same bit
for bit, whatever the chunking. A worker lost mid-run is Dask's to retry; nothing here retries.

What crosses the network per task: the job (paths and settings, and the mask once, scattered) one
way, the chunk's fields back — frames × 2 × the spectral grid × 4 bytes (64 frames of a 640×420
fork: 8.6 MB). The reduce is a copy into the volume.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager

from vfxmodal.analysis import FieldJob, field_chunk
from vfxmodal.errors import ParameterError

log = logging.getLogger("vfxmodal")


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ParameterError("--workers/--scheduler need Dask: pip install 'vfxmodal[dask]'") from None
    return distributed


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None) -> Iterator:
    """A client of the cluster at ``scheduler`` (tcp://host:port), or of a local cluster of
    ``workers`` processes (one thread each) made for the run and closed after it."""
    distributed = _distributed()
    if scheduler:
        try:
            client = distributed.Client(scheduler, timeout=30)
        except OSError as exc:
            raise ParameterError(f"--scheduler: cannot reach the Dask scheduler at {scheduler} ({exc})") from None
        try:
            yield client
        finally:
            client.close()
        return
    if not workers or workers < 1:
        raise ParameterError(f"--workers: expected at least 1 worker, got {workers!r}")
    with (
        distributed.LocalCluster(  # on this machine only, the dashboard included
            n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0"
        ) as cluster,
        distributed.Client(cluster) as client,
    ):
        yield client


def dask_runner(client):
    """A ``run_chunks`` for :func:`vfxmodal.analysis.compute_mode_bank` on ``client``."""
    distributed = _distributed()

    def run(job: FieldJob, ranges: list[tuple[int, int]]):
        shared = client.scatter(job, broadcast=True)
        futures = {client.submit(field_chunk, shared, a, b, pure=False): a for a, b in ranges}
        total = sum(b - a + 1 for a, b in ranges)
        done = 0
        for fut in distributed.as_completed(futures):
            fields = fut.result()
            done += len(fields)
            log.info("dask flow: %d/%d frames", done, total)
            yield futures[fut], fields
            fut.release()

    return run
