"""Interrupts that leave a long run in a consistent state (no physics, no I/O).

A signal handler may run between any two bytecodes, e.g. after a kernel returned but before the
driver booked its result; raising there (Python's default ``KeyboardInterrupt``) checkpoints a
state that is one batch out of step.  Inside :class:`StopFlag`, SIGINT and SIGTERM (what
schedulers and Dask send on preemption) only set a flag; the driver checks it between kernel
calls, where all bookkeeping is consistent, saves its checkpoint and raises
``KeyboardInterrupt`` itself.
"""

from __future__ import annotations

import signal
import threading

__all__ = ["StopFlag"]


class StopFlag:
    """Context manager: ``flag.raised`` becomes the signal number once SIGINT/SIGTERM arrive.

    Handlers are installed only in the main thread (elsewhere signals cannot arrive) and the
    previous handlers are restored on exit.  ``check()`` raises ``KeyboardInterrupt`` when a
    signal was received.
    """

    def __init__(self):
        self.raised = None
        self._old = {}

    def _handler(self, signum, frame):
        self.raised = signum

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if SIGINT or SIGTERM arrived since entry."""
        if self.raised is not None:
            raise KeyboardInterrupt

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, exc_type, exc, tb):
        for sig, old in self._old.items():
            signal.signal(sig, old)
        if exc_type is None and self.raised is not None:
            # arrived after the driver's last check: act on it now rather than lose it (the
            # driver's handler then saves the final, consistent state)
            raise KeyboardInterrupt
        return False
