"""The executor seam: the one place that knows how jobs are spread over processes.

:func:`map_unordered` calls a picklable function on each item with one of:

- ``None`` or ``1``: serially, in this process;
- an ``int`` n > 1: a pool of n forked worker processes (``concurrent.futures``);
- any :class:`concurrent.futures.Executor` the caller made (a process pool, or a Dask
  ``distributed.Client``'s executor): the caller owns and closes it.

:func:`open_executor` makes the executor of the command line's ``--workers`` and
``--scheduler``: local processes, a Dask ``LocalCluster`` on this machine, or an existing Dask
cluster (docs/sweep.md); :func:`shared_pool` keeps one local pool for several calls in a row (a
whole job, as ``feeddrive reproduce``). When the caller stops early (an exception, a closed
generator, Ctrl-C), the calls not yet started are cancelled; the ones running finish.

MuJoCo's control callback is process-global (docs/architecture.md), so jobs that run MuJoCo go
to processes, never to threads of one process: Dask workers run one thread each.
"""

from __future__ import annotations

import ctypes
import functools
import itertools
import logging
import multiprocessing as mp
import os
import signal
import socket
import sys
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import CancelledError, Executor, Future, ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, TypeVar

from feeddrive_mj.runs import interrupts

T = TypeVar("T")
R = TypeVar("R")

#: What :func:`map_unordered` accepts as its ``executor``.
ExecutorLike = int | Executor | None


def worker_count(executor: ExecutorLike, n_items: int) -> int:
    """Processes an ``int``/``None`` executor choice stands for (at most one per item).

    ``None`` means the CPU count.
    """
    if isinstance(executor, Executor):
        raise TypeError("worker_count: an Executor object sets its own size")
    n = executor if executor is not None else (os.cpu_count() or 1)
    return max(1, min(int(n), n_items))


def die_with_parent(parent: int | None = None) -> None:
    """Make this (worker) process end when its parent process ends, however it ends (a
    SIGKILL, the kernel's OOM killer): Linux's ``PR_SET_PDEATHSIG``; elsewhere nothing.

    ``parent``: the pid the worker was started by; if it is gone already (it died before
    this call), the worker ends now.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):  # pragma: no cover - no prctl: nothing to do
            return
    if parent is not None and os.getppid() != parent:
        os._exit(1)


#: prctl(2)'s option number (linux/prctl.h).
_PR_SET_PDEATHSIG = 1


def _pool(n: int) -> ProcessPoolExecutor:
    """A pool of ``n`` forked workers that end with this process (:func:`die_with_parent`)."""
    return ProcessPoolExecutor(
        max_workers=n,
        mp_context=mp.get_context("fork"),
        initializer=die_with_parent,
        initargs=(os.getpid(),),
    )


@contextmanager
def shared_pool(executor: ExecutorLike, n_items: int) -> Iterator[ExecutorLike]:
    """One pool for several :func:`map_unordered` / :func:`map_ordered` calls in a row.

    For an ``int``/``None`` choice of more than one worker (for ``n_items`` jobs at most),
    yields a pool of forked workers that the calls share and closes it on exit, so the
    workers are forked (and import their modules) once for a whole job. An ``Executor`` or a
    serial choice is yielded as it is.
    """
    if isinstance(executor, Executor) or worker_count(executor, n_items) <= 1:
        yield executor
        return
    n = worker_count(executor, n_items)
    with _pool(n) as pool:
        yield pool


def map_unordered(
    fn: Callable[[T], R],
    items: Sequence[T] | Iterable[T],
    executor: ExecutorLike = None,
    return_exceptions: bool = False,
    n_items: int | None = None,
) -> Iterator[tuple[int, Any]]:
    """Yield ``(index, fn(items[index]))`` as each call finishes (serial calls: in order).

    ``items`` may be an iterator (then ``n_items`` says how many it yields): the items are
    taken from it as workers free up, at most :data:`IN_FLIGHT_PER_WORKER` per worker ahead,
    so a long list of jobs is never made at once. An exception raised by ``fn`` (or by the
    executor for it: a lost worker) is raised here, when its result is reached; with
    ``return_exceptions`` it is yielded in place of the result.
    """
    if n_items is None:
        n_items = len(items)  # type: ignore[arg-type]
    if not n_items:
        return
    if isinstance(executor, Executor):
        yield from _submit(executor, fn, items, return_exceptions, IN_FLIGHT_EXECUTOR)
        return
    n = worker_count(executor, n_items)
    if n <= 1:
        for i, item in enumerate(items):
            try:
                value: Any = fn(item)
            except Exception as exc:
                if not return_exceptions:
                    raise
                value = exc
            yield i, value
        return
    with _pool(n) as pool:
        yield from _submit(pool, fn, items, return_exceptions, IN_FLIGHT_PER_WORKER * n)


#: Jobs handed to the executor ahead of their turn: per local worker, and in all for an
#: executor whose size is not known here (a Dask cluster's).
IN_FLIGHT_PER_WORKER = 4
IN_FLIGHT_EXECUTOR = 256


def map_ordered(fn: Callable[[T], R], items: Sequence[T], executor: ExecutorLike = None) -> list[R]:
    """``[fn(item) for item in items]``, spread as :func:`map_unordered` spreads it."""
    out: list[Any] = [None] * len(items)
    for i, value in map_unordered(fn, items, executor):
        out[i] = value
    return out


def submit_each(
    fn: Callable[[T], R], items: Sequence[T], executor: ExecutorLike = None
) -> list[Callable[[], R]]:
    """Start ``fn(item)`` for every item now and return, per item, a function that waits for
    its result (raising its exception).

    On an ``Executor`` (a :func:`shared_pool`) the calls run while the caller goes on with its
    own work; with a serial choice each call runs when its result is first asked for (ask once).
    """
    if isinstance(executor, Executor):
        return [executor.submit(fn, item).result for item in items]
    return [functools.partial(fn, item) for item in items]


def _submit(
    pool: Executor,
    fn: Callable[[T], R],
    items: Iterable[T],
    return_exceptions: bool = False,
    window: int = IN_FLIGHT_EXECUTOR,
) -> Iterator[tuple[int, Any]]:
    source = enumerate(items)
    pending: dict[Future, int] = {}

    def top_up() -> None:
        # Interrupts wait while a call is handed over, so that one never lands inside the
        # executor's own bookkeeping (a Dask client's submit takes its locks and hands the call
        # to its event-loop thread); it is raised when the submit returns (.interrupts.deferred).
        for i, item in itertools.islice(source, max(0, window - len(pending))):
            with interrupts.deferred():
                pending[pool.submit(fn, item)] = i

    try:
        top_up()
        while pending:
            fut = next(as_completed(list(pending)))
            i = pending.pop(fut)  # a result once handed over is not held here any longer
            exc = _exception(fut) if return_exceptions else None
            value = exc if exc is not None else fut.result()
            top_up()
            yield i, value
    finally:  # stopped early: the calls not yet started never start
        for fut in pending:
            fut.cancel()


def _exception(fut: Future) -> BaseException | None:
    """The future's exception; a cancelled future's is its CancelledError."""
    try:
        return fut.exception()
    except CancelledError as exc:
        return exc


#: How long to wait for a Dask scheduler to answer, and for its first worker [s].
CONNECT_TIMEOUT_S = 30.0
WORKER_WAIT_S = 60.0


@contextmanager
def open_executor(
    workers: int | None = None, scheduler: str | None = None, n_items: int | None = None
) -> Iterator[Any]:
    """The executor for ``workers`` and ``scheduler``, closed on leaving the block.

    Parameters
    ----------
    workers : int or None
        Local worker processes (None: the CPU count), at most ``n_items``. With
        ``scheduler="local"``: the ``LocalCluster``'s worker processes (at most ``n_items``
        too). Not used with a scheduler address.
    scheduler : str or None
        None: local processes (``concurrent.futures``); ``"local"``: a Dask ``LocalCluster``
        started here, one thread per worker process; an address (``tcp://HOST:PORT``): an
        existing Dask cluster, whose workers the user started (``dask worker ADDRESS
        --nthreads 1``).
    n_items : int or None
        The number of jobs (caps the local workers).

    Yields
    ------
    int, None or concurrent.futures.Executor
        What :func:`map_unordered` takes as ``executor``.

    Raises
    ------
    ValueError
        One line naming ``--scheduler``: a malformed address, a scheduler that does not answer
        within :data:`CONNECT_TIMEOUT_S` (nothing listening, an unroutable address, a server
        that is not a Dask scheduler), no worker.
    """
    if scheduler is None:
        yield workers if n_items is None else worker_count(workers, n_items)
        return
    if scheduler != "local":
        check_address(scheduler)
    from distributed import Client, LocalCluster

    if scheduler == "local":
        n = workers if workers is not None else (os.cpu_count() or 1)
        n = max(1, min(n, n_items)) if n_items is not None else n
        with (
            LocalCluster(
                n_workers=n,
                threads_per_worker=1,
                processes=True,
                # any free port: the scheduler's HTTP server starts even without a dashboard,
                # and its default port (8787) is taken by any other cluster on the machine
                dashboard_address=":0",
                silence_logs=logging.CRITICAL,  # a Ctrl-C prints one line, not the workers'
            ) as cluster,
            Client(cluster) as client,
        ):
            client.run(_quiet_worker, os.getpid())
            yield client.get_executor(pure=False)
        return
    probe(scheduler)
    try:
        client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
    except Exception as exc:  # any failure to connect: one line naming the option
        raise ValueError(
            f"--scheduler: cannot connect to {scheduler} ({' '.join(str(exc).split())})"
        ) from None
    with client:
        try:
            client.wait_for_workers(1, timeout=WORKER_WAIT_S)
        except (OSError, TimeoutError):
            raise ValueError(
                f"--scheduler: no worker joined {scheduler} within {WORKER_WAIT_S:g} s "
                f"(start one with: dask worker {scheduler} --nthreads 1)"
            ) from None
        _warn_threads(client.scheduler_info().get("workers", {}))
        yield client.get_executor(pure=False)


def _quiet_worker(parent: int) -> None:
    """In each LocalCluster worker: end with the sweep's process, leave Ctrl-C to it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    del parent


def check_address(address: str) -> tuple[str, str, int | None]:
    """``(scheme, host, port)`` of a scheduler address, or a one-line ValueError naming
    ``--scheduler``: ``local``, or ``tcp://HOST:PORT`` (also ``tls://``), the port an integer
    1 .. 65535."""
    scheme, sep, rest = address.partition("://")
    if not sep or scheme not in SCHEMES or not rest:
        raise ValueError(
            f"--scheduler: must be 'local' or an address such as tcp://HOST:8786, got {address!r}"
        )
    host, colon, port_text = rest.rpartition(":")
    if not colon:
        host, port_text = rest, ""
    host = host.removeprefix("[").removesuffix("]")
    if not host or any(c in host for c in "/ ?#@"):
        raise ValueError(f"--scheduler: no host name in {address!r} (tcp://HOST:PORT)")
    if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise ValueError(
            f"--scheduler: the port of {address!r} must be an integer 1 .. 65535 "
            f"(tcp://HOST:PORT), got {port_text!r}"
        )
    return scheme, host, int(port_text)


#: Address schemes of Dask's comms that a sweep may use.
SCHEMES = ("tcp", "tls")


def probe(address: str, timeout: float | None = None) -> None:
    """Check, within ``timeout`` (:data:`CONNECT_TIMEOUT_S`), that a Dask scheduler answers at
    ``address``: a scheduler sends its handshake as soon as it accepts a connection, so a
    server that accepts and says nothing (an HTTP server, a stuck process) is refused too.
    A ``tls://`` address is left to Dask (its server speaks only after the TLS hello)."""
    scheme, host, port = check_address(address)
    if scheme != "tcp":
        return
    timeout = CONNECT_TIMEOUT_S if timeout is None else timeout
    try:
        with socket.create_connection((host, port), timeout=timeout) as sock:
            sock.settimeout(timeout)
            first = sock.recv(1)
    except TimeoutError:
        raise ValueError(
            f"--scheduler: no Dask scheduler answered at {address} within {timeout:g} s"
        ) from None
    except OSError as exc:
        from feeddrive_mj.checks import os_error_words

        raise ValueError(
            f"--scheduler: cannot connect to {address} ({os_error_words(exc)})"
        ) from None
    if not first:
        raise ValueError(f"--scheduler: {address} closed the connection; not a Dask scheduler")


def _warn_threads(workers: dict[str, dict[str, Any]]) -> None:
    """One line on stderr if a Dask worker runs several threads (runs would serialise)."""
    many = {addr: w.get("nthreads", 1) for addr, w in workers.items() if w.get("nthreads", 1) > 1}
    if many:
        addr, n = next(iter(many.items()))
        print(
            f"feeddrive: warning: dask worker {addr} runs {n} threads; MuJoCo runs in one "
            "process take turns (start workers with --nthreads 1 and more processes)",
            file=sys.stderr,
        )
