"""Stopping long jobs on SIGINT (Ctrl-C) and SIGTERM, also from inside native solvers.

A native library that polls Python for signals (casadi's IPOPT does, between iterations)
sees the ``KeyboardInterrupt`` a handler raises, stops, and *swallows* it: the call
returns as a failure (IPOPT: ``NonIpopt_Exception_Thrown``), which a caller would record
as a genuine outcome. Inside :func:`stop_on_signals` a received signal is remembered as
well as raised, so that :func:`raise_if_interrupted` after such a call (or the context's
exit) raises :class:`Interrupted` even when the native code cleared the exception.

Usage::

    with stop_on_signals():           # SIGINT / SIGTERM raise Interrupted in here
        for item in work:
            out = native_call(item)   # may return early when a signal came in
            raise_if_interrupted()    # ... so never record ``out`` as a result then
            record(out)

Handlers are installed only from the main thread (Python's rule); elsewhere, and for a
signal the process ignores (``SIG_IGN``, e.g. under ``nohup``), the context changes
nothing. The previous handlers are restored on exit; contexts nest.
"""

from __future__ import annotations

import signal
import threading
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Sequence

STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


class Interrupted(KeyboardInterrupt):
    """A job stopped by a signal. ``signum``; ``exit_code`` = 128 + signum (130 for SIGINT,
    143 for SIGTERM), the status a shell reports for a process the signal ended.

    A ``KeyboardInterrupt`` (not an ``Exception``), so ``except Exception`` does not swallow it.
    """

    def __init__(self, signum: int, message: str = ""):
        self.signum = int(signum)
        super().__init__(message or f"interrupted by {signal_name(self.signum)}")

    @property
    def exit_code(self) -> int:
        return 128 + self.signum

    def __reduce__(self):  # from a pool worker back to the parent
        return (type(self), (self.signum, str(self)))


def signal_name(signum: int) -> str:
    """``"SIGINT"`` for 2 ...; the number itself for a signal Python does not name."""
    try:
        return signal.Signals(signum).name
    except ValueError:
        return str(signum)


_received: list[int] = []  # signals received inside the innermost active context, oldest first
_depth = 0


def _handler(signum, frame) -> None:
    _received.append(signum)
    raise Interrupted(signum)


def raise_if_interrupted() -> None:
    """Raise :class:`Interrupted` if a signal came in since the outermost active
    :func:`stop_on_signals` was entered (whether or not its exception was swallowed)."""
    if _received:
        raise Interrupted(_received[0])


def interrupted() -> bool:
    """Whether a stop signal came in inside the active :func:`stop_on_signals` contexts."""
    return bool(_received)


@contextmanager
def stop_on_signals(signals: tuple[int, ...] = STOP_SIGNALS) -> Iterator[None]:
    """Within: each of ``signals`` raises :class:`Interrupted` and is remembered; on a
    normal exit a remembered signal is raised (it was swallowed on the way)."""
    global _depth
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {}
    for s in signals:
        old = signal.getsignal(s)
        if old is signal.SIG_IGN:
            continue
        previous[s] = signal.SIG_DFL if old is None else old  # None: set outside Python
        signal.signal(s, _handler)
    _depth += 1
    try:
        yield
        raise_if_interrupted()
    finally:
        _depth -= 1
        for s, old in previous.items():
            signal.signal(s, old)
        if _depth == 0:
            _received.clear()


def ignore_sigint() -> None:
    """Pool-worker initializer: Ctrl-C reaches the whole process group; the parent, not
    each worker, decides what stops (:func:`pool_map` kills its workers at once)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def pool_map(fn: Callable[..., Any], calls: Sequence[tuple], workers: int) -> Iterator[tuple[int, Any]]:
    """``fn(*calls[i])`` in a pool of ``workers`` spawned processes; yields ``(i, result)``
    in the order the calls finish. When the caller stops early, a call fails or a signal
    interrupts the parent, the pending calls are cancelled and the workers SIGKILLed at
    once (not waited for: a long call would delay the stop by its whole length), so
    results only ever come from calls that finished. Workers ignore SIGINT."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed

    before = set(mp.active_children())
    ex = ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"), initializer=ignore_sigint)
    try:
        futs = {ex.submit(fn, *args): i for i, args in enumerate(calls)}
        for f in as_completed(futs):
            yield futs[f], f.result()
    except BaseException:
        ex.shutdown(wait=False, cancel_futures=True)
        left = [p for p in mp.active_children() if p not in before]
        for p in left:
            p.kill()
        for p in left:
            p.join()
        raise
    ex.shutdown()


__all__ = ["Interrupted", "signal_name", "ignore_sigint", "pool_map", "STOP_SIGNALS", "interrupted", "raise_if_interrupted", "stop_on_signals"]
