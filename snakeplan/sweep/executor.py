"""Run a sweep's jobs, serially in this process or on Dask, through one loop over futures.

A job is ``(pid, fn, args)``; an argument ``("result-of", pid)`` stands for the result of an
earlier job, so the jobs form the continuation tree. :meth:`Executor.run` submits a job once
the job it continues from has finished and yields ``(pid, result)`` as jobs finish. The two
backends differ only in :meth:`~Executor.submit` and :meth:`~Executor.first_completed`:

- :class:`SerialExecutor` returns :class:`concurrent.futures.Future` objects and runs one
  call per :meth:`~SerialExecutor.first_completed`, the earliest submitted job first, so a
  serial sweep runs the jobs in the order given; an exception (an interrupt included)
  propagates from the loop, as from any call in this process.
- :class:`DaskExecutor` submits to a ``dask.distributed`` client (a single-threaded
  LocalCluster of its own, an existing scheduler, or a given client); a job that raised
  (its worker died twice) yields ``{"error": message}`` and the jobs continuing from it get
  None (a cold start) instead of its result, since a dependency on a failed future would
  fail them too.
"""

from __future__ import annotations

import logging
import uuid
from concurrent.futures import Future

from ..errors import InputError, SnakeplanError


def is_reference(arg) -> bool:
    """Tell whether a job argument stands for an earlier job's result (``("result-of", pid)``).

    Parameters
    ----------
    arg : object
        One argument of a job.

    Returns
    -------
    bool
        True for a tuple ``("result-of", pid)``.
    """
    return isinstance(arg, tuple) and len(arg) == 2 and arg[0] == "result-of"


class Executor:
    """The loop shared by both backends; a backend supplies ``submit`` and ``first_completed``.

    Attributes
    ----------
    workers : int
        Workers the jobs run on (0: serially in this process).
    """

    workers = 0

    def submit(self, fn, args: list, key: str, priority: int):
        """Start ``fn(*args)`` (a future in ``args`` stands for its result) and return its future.

        Parameters
        ----------
        fn : callable
            The job's function.
        args : list
            Its arguments; a future of this backend stands for that job's result.
        key : str
            A name of the job unique within the run.
        priority : int
            The job's rank in the order given (lower first).

        Returns
        -------
        future
            The job's future (of the backend's kind).

        Raises
        ------
        NotImplementedError
            Always: a backend supplies it.
        """
        raise NotImplementedError

    def first_completed(self, futures: list) -> list:
        """Wait until at least one of ``futures`` is done and return the done ones, in order.

        Parameters
        ----------
        futures : list of future
            The futures of the jobs still pending.

        Returns
        -------
        list of future
            The done ones, in the order of ``futures``.

        Raises
        ------
        NotImplementedError
            Always: a backend supplies it.
        """
        raise NotImplementedError

    def failed(self, future, exc: Exception) -> dict:
        """Return the result that stands for a job that raised ``exc``.

        A serial job's exception propagates from :meth:`SerialExecutor.first_completed`
        instead, so this serves the Dask backend.

        Parameters
        ----------
        future : future
            The job's future.
        exc : Exception
            What its result raised.

        Returns
        -------
        dict
            ``{"error": "<exception type>: <message>"}``.
        """
        return {"error": f"{type(exc).__name__}: {exc}"}

    def cancel(self, futures) -> None:
        """Cancel jobs that have not run (the loop was left early).

        Parameters
        ----------
        futures : list of future
            The futures of the jobs still pending.
        """
        for fut in futures:
            fut.cancel()

    def close(self) -> None:
        """Release what the executor started (nothing for the serial backend)."""

    def run(self, jobs):
        """Run the jobs, each once the job it continues from has finished.

        Parameters
        ----------
        jobs : list of (str, callable, list)
            ``(pid, fn, args)`` in dependency order; at most one argument of a job is a
            reference ``("result-of", pid)`` to an earlier job.

        Yields
        ------
        (str, dict)
            The pid of a finished job and its result (``{"error": message}`` for a job that
            raised on Dask).
        """
        tag = uuid.uuid4().hex[:8]
        children, pending = {}, {}
        rank = {job[0]: i for i, job in enumerate(jobs)}

        def launch(job, parent):
            pid, fn, args = job
            fut = self.submit(fn, [parent if is_reference(a) else a for a in args], key=f"snakeplan-{pid}-{tag}",
                              priority=rank[pid])
            pending[fut] = pid

        for job in jobs:
            refs = [a[1] for a in job[2] if is_reference(a)]
            if refs:
                children.setdefault(refs[0], []).append(job)
            else:
                launch(job, None)
        try:
            while pending:
                for fut in self.first_completed(list(pending)):
                    pid = pending.pop(fut)
                    try:
                        res, ok = fut.result(), True
                    except Exception as exc:  # noqa: BLE001 - a worker died twice, or the task could not be shipped
                        res, ok = self.failed(fut, exc), False
                    for job in children.pop(pid, []):
                        launch(job, fut if ok else None)
                    yield pid, res
        finally:
            self.cancel(list(pending))


class SerialExecutor(Executor):
    """Jobs run one at a time in this process, the earliest submitted first.

    The constructor takes no parameters; ``workers`` is 0. A job's exception (an interrupt
    included) propagates from :meth:`first_completed`, and so from :meth:`Executor.run`.
    """

    def __init__(self):
        self._queue: list[tuple[int, Future, object, list]] = []

    def submit(self, fn, args, key, priority):
        """Queue ``fn(*args)``; it runs when :meth:`first_completed` reaches it.

        Parameters
        ----------
        fn : callable
            The job's function.
        args : list
            Its arguments; a :class:`concurrent.futures.Future` stands for that job's result.
        key : str
            A name of the job (unused here).
        priority : int
            The job's rank in the order given: the lowest queued runs first.

        Returns
        -------
        concurrent.futures.Future
            The job's future, done once the call has run.
        """
        fut = Future()
        self._queue.append((priority, fut, fn, args))
        return fut

    def first_completed(self, futures):
        """Run the queued call of lowest priority number and return its future.

        Parameters
        ----------
        futures : list of concurrent.futures.Future
            The futures of the jobs still pending (the queue decides which runs).

        Returns
        -------
        list of concurrent.futures.Future
            The one future of the call that ran, done with its result.
        """
        self._queue.sort(key=lambda item: item[0])
        _, fut, fn, args = self._queue.pop(0)
        fut.set_running_or_notify_cancel()
        # (a parent's future is done: its result is the argument)
        fut.set_result(fn(*[a.result() if isinstance(a, Future) else a for a in args]))
        return [fut]

    def cancel(self, futures):
        """Forget the queued calls.

        Parameters
        ----------
        futures : list of concurrent.futures.Future
            The futures of the jobs still pending (all queued calls are forgotten).
        """
        self._queue.clear()


class DaskExecutor(Executor):
    """Jobs run on a Dask cluster: its own LocalCluster, an existing scheduler, or a client.

    Its own LocalCluster has one single-threaded process per worker (CasADi and IPOPT hold
    the GIL). A job is retried once if its worker dies; one that raised yields
    ``{"error": message}`` (:meth:`Executor.failed`).

    Parameters
    ----------
    workers : int
        Processes of the LocalCluster to start (without ``scheduler`` and ``client``).
    scheduler : str or None
        Address of an existing scheduler (``tcp://HOST:PORT``).
    client : dask.distributed.Client or None
        An existing client; it stays open after :meth:`close`.

    Attributes
    ----------
    client : dask.distributed.Client
        The client the jobs are submitted to.
    cluster : dask.distributed.LocalCluster or None
        The LocalCluster this executor started (None with ``scheduler`` or ``client``).
    own : bool
        Whether :meth:`close` closes the client (it started it).
    workers : int
        The client's workers (their thread count, at least 1).

    Raises
    ------
    SnakeplanError
        Dask is not installed, or the scheduler cannot be reached.
    InputError
        ``scheduler`` is not a scheduler address.
    """

    def __init__(self, workers: int, scheduler: str | None = None, client=None):
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise SnakeplanError("sweeps on several workers run on Dask: pip install 'dask[distributed]' "
                                 "(or snakeplan[sweep]); --workers 0 runs serially without it") from None
        self.cluster, self.own = None, False
        if client is None:
            if scheduler is not None:
                try:
                    client = Client(scheduler, timeout="20s")
                except (OSError, TimeoutError) as exc:
                    raise SnakeplanError(f"cannot reach the Dask scheduler at {scheduler} ({exc})") from None
                except (ValueError, TypeError) as exc:
                    raise InputError(f"--scheduler {scheduler!r} is not a Dask scheduler address "
                                     f"(tcp://HOST:PORT): {exc}") from None
            else:
                # one single-threaded process per worker: CasADi and IPOPT hold the GIL
                self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                            dashboard_address=None, silence_logs=logging.ERROR)
                client = Client(self.cluster)
            self.own = True
        self.client = client
        self.workers = max(len(client.nthreads()), 1)

    def submit(self, fn, args, key, priority):
        """Submit to the client (a parent's future in ``args`` is resolved on the worker).

        Parameters
        ----------
        fn : callable
            The job's function.
        args : list
            Its arguments; a Dask future stands for that job's result.
        key : str
            The task's key on the scheduler, unique within the run.
        priority : int
            The job's rank in the order given (Dask runs higher priorities first: it gets
            ``-priority``).

        Returns
        -------
        dask.distributed.Future
            The job's future (not pure; retried once).
        """
        return self.client.submit(fn, *args, key=key, pure=False, retries=1, priority=-priority)

    def first_completed(self, futures):
        """Wait for the first of ``futures`` to finish; return the finished ones in order.

        Parameters
        ----------
        futures : list of dask.distributed.Future
            The futures of the jobs still pending.

        Returns
        -------
        list of dask.distributed.Future
            The finished ones, in the order of ``futures``.
        """
        from dask.distributed import wait

        done = wait(futures, return_when="FIRST_COMPLETED").done
        return [f for f in futures if f in done]

    def close(self):
        """Close the client and the cluster this executor started."""
        if self.own:
            self.client.close()
            if self.cluster is not None:
                self.cluster.close()


def make_executor(workers: int, scheduler: str | None = None, client=None) -> Executor:
    """Return the executor for a sweep.

    Parameters
    ----------
    workers : int
        0 without ``scheduler`` and ``client``: serially in this process; else the processes
        of a Dask LocalCluster.
    scheduler : str or None
        Address of an existing Dask scheduler.
    client : dask.distributed.Client or None
        An existing Dask client.

    Returns
    -------
    Executor
        A :class:`SerialExecutor` for ``workers`` 0 without ``scheduler`` and ``client``,
        else a :class:`DaskExecutor`.

    Raises
    ------
    SnakeplanError
        Dask is not installed, or the scheduler cannot be reached (:class:`DaskExecutor`).
    InputError
        ``scheduler`` is not a scheduler address.
    """
    if client is None and scheduler is None and workers == 0:
        return SerialExecutor()
    return DaskExecutor(workers, scheduler, client)
