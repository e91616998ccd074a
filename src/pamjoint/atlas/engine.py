"""One engine for every atlas: a joint's cycles, another plant's (the model protocol) and
a walker's gaits.

An atlas is a grid cut into chunks. The engine reads back the chunks its store has kept,
computes the others (in this process, as the grid says, or as the tasks of a Dask
cluster), keeps each in the store as it finishes, so that the same call after an
interruption resumes where it stopped, and reports the progress of them all in one
report; it then builds the dataset and stores it. What a chunk is, how one is solved and
what the dataset holds is the grid's: a :class:`GridRun`.
"""

from __future__ import annotations

import itertools

from ..errors import ParameterError
from ..progress import Progress
from ..validate import check_path
from .store import AtlasStore

__all__ = ["GridRun", "run", "run_on_dask"]


class GridRun:
    """One atlas being computed: its grid, its chunks and the results absorbed so far.
    A subclass defines every method below but ``weight``."""

    label = "atlas"  # the progress report's name
    unit = "chunks"  # what the report counts

    def signature(self) -> str:
        """The hash that names the atlas in its store (a store of another is refused)."""
        raise NotImplementedError

    def chunk_shapes(self) -> list[tuple[int, int]]:
        """The shape of each chunk's rows, as stored."""
        raise NotImplementedError

    def weight(self, k: int) -> int:
        """How much chunk ``k`` counts in the progress report."""
        return 1

    def absorb(self, k: int, rows) -> None:
        """Take in chunk ``k``'s rows (read back or computed)."""
        raise NotImplementedError

    def solve_here(self, pending: list[int], finish, report) -> None:
        """Compute the ``pending`` chunks in this process, calling ``finish(k, rows)`` as
        each is done (``report(done)`` may tell progress within a chunk)."""
        raise NotImplementedError

    def task(self, k: int, pending: list[int]) -> tuple:
        """``(fn, args)``: chunk ``k`` as a Dask task, ``fn(*args)`` its rows (``pending``:
        the chunks still to compute, ``k`` among them)."""
        raise NotImplementedError

    def dataset(self):
        """The atlas's ``xarray.Dataset``, once every chunk is absorbed."""
        raise NotImplementedError


def run(grid: GridRun, *, store=None, overwrite=False, wait=False, client=None, progress=None):
    """The dataset of ``grid``: read back from ``store`` if it holds this atlas finished,
    else computed (resuming from the chunks it kept) and stored. ``client``: a
    ``dask.distributed.Client`` whose tasks compute the chunks; ``progress`` as
    :class:`pamjoint.progress.Progress` takes it."""
    cstore = None
    if store is not None:
        cstore = AtlasStore(
            check_path("store", store), grid.signature(), overwrite=overwrite, wait=wait
        )
        finished = cstore.open()
        if finished is not None:
            return finished
    try:
        shapes = grid.chunk_shapes()
        total = sum(grid.weight(k) for k in range(len(shapes)))
        with Progress(grid.label, total, grid.unit, progress) as report:
            done, pending = 0, []
            for k, shape in enumerate(shapes):
                rows = cstore.load_chunk(k, shape) if cstore else None
                if rows is None:
                    pending.append(k)
                else:
                    grid.absorb(k, rows)
                    done += grid.weight(k)
            if done:
                report(done)

            def finish(k, rows):
                nonlocal done
                if cstore:
                    cstore.save_chunk(k, rows)
                grid.absorb(k, rows)
                done += grid.weight(k)
                if report.done != done:  # not told already from within the chunk
                    report(done)

            if client is not None:
                run_on_dask(client, pending, lambda k: grid.task(k, pending), finish)
            else:
                grid.solve_here(pending, finish, report)
        ds = grid.dataset()
        if cstore is not None:
            cstore.finish(ds)
        return ds
    finally:
        if cstore is not None:
            cstore.close()


def run_on_dask(client, pending, task, finish):
    """Every k of ``pending`` as a Dask task ``fn(*args)`` with ``(fn, args) = task(k)``,
    twice as many in flight as the cluster has threads; ``finish(k, result)`` as each one
    ends."""
    from distributed import as_completed

    try:
        nworkers = max(1, sum(client.nthreads().values()))
    except Exception as exc:  # noqa: BLE001
        raise ParameterError(f"the Dask cluster does not answer: {exc}") from None
    todo = iter(pending)
    keys = {}

    def submit(k):
        fn, args = task(k)
        fut = client.submit(fn, *args, pure=False)
        keys[fut.key] = k
        return fut

    first = [submit(k) for k in itertools.islice(todo, 2 * nworkers)]
    seq = as_completed(first)
    for fut in seq:
        k = keys.pop(fut.key)
        finish(k, fut.result())
        fut.release()
        nxt = next(todo, None)
        if nxt is not None:
            seq.add(submit(nxt))
