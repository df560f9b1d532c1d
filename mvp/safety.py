"""Stop-on-exit: make sure vehicles stop however a program ends.

A :class:`StopGuard` runs a stop callback exactly once when the interpreter
exits normally (``atexit``), on SIGINT (then raises :class:`KeyboardInterrupt`
as Python would), and on SIGTERM (then exits with status 143, as the default
handler would). Crashes inside a control loop are handled by the fleet's and
the radio link's context managers; this guard covers the rest.

Signal handlers can only be installed from the main thread; elsewhere the guard
still covers ``atexit`` and says so in :attr:`StopGuard.signals`. A handler
another library installed since the last guard (or ``SIG_IGN``) is chained: each
new guard puts the stop handler back in front of it, and it still runs (or, for
``SIG_IGN``, the signal is still ignored) after the vehicles are stopped.

Example
-------
>>> guard = StopGuard(lambda: print("all stop"), name="demo")
>>> guard.trigger()          # what atexit / SIGINT / SIGTERM would do
all stop
>>> guard.release()
"""

from __future__ import annotations

import atexit
import signal
import sys
import threading
import weakref
from typing import Callable

__all__ = ["StopGuard"]

_HANDLED = (signal.SIGINT, signal.SIGTERM)


class _Chain:
    """Per-process record of the live guards, newest last; installed once as the signal handler."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.guards: "weakref.WeakValueDictionary[int, StopGuard]" = weakref.WeakValueDictionary()
        self.previous: dict[int, object] = {}
        self.installed = False
        self._handling = False

    def install(self) -> bool:
        """Put :meth:`handle` in front of the current handlers (again, if something replaced it)."""
        if threading.current_thread() is not threading.main_thread():
            return self.installed
        for sig in _HANDLED:
            current = signal.getsignal(sig)
            if current != self.handle:
                self.previous[sig] = current
                signal.signal(sig, self.handle)
        self.installed = True
        return True

    def handle(self, signum, frame) -> None:
        if self._handling:       # a chained handler that calls the one it replaced: us
            return
        self._handling = True
        try:
            self.trigger_all()
            previous = self.previous.get(signum)
            if previous == signal.SIG_IGN:
                return
            if callable(previous) and previous not in (signal.default_int_handler, self.handle):
                previous(signum, frame)
                return
        finally:
            self._handling = False
        if signum == signal.SIGINT:
            raise KeyboardInterrupt
        sys.exit(128 + signum)

    def trigger_all(self) -> None:
        with self.lock:
            guards = sorted(self.guards.items(), reverse=True)
        for _, guard in guards:
            guard.trigger()


_CHAIN = _Chain()


class StopGuard:
    """Run ``callback`` once on exit, SIGINT or SIGTERM, until :meth:`release` is called.

    Parameters
    ----------
    callback : callable
        Called with no arguments; should stop the vehicles. It must be safe to call
        more than once, and should not block for long.
    name : str
        What is being guarded, for error messages.
    """

    _counter = 0

    def __init__(self, callback: Callable[[], object], name: str = "fleet") -> None:
        if not callable(callback):
            raise TypeError(f"StopGuard callback must be callable; got {callback!r}")
        self.name = name
        self._callback: Callable[[], object] | None = callback
        self._lock = threading.Lock()
        StopGuard._counter += 1
        self._key = StopGuard._counter
        with _CHAIN.lock:
            _CHAIN.guards[self._key] = self
        self.signals = _CHAIN.install()
        """Whether SIGINT/SIGTERM are covered (False when created outside the main thread)."""
        self._atexit = self.trigger
        atexit.register(self._atexit)

    @property
    def active(self) -> bool:
        """True until the guard has fired or been released."""
        return self._callback is not None

    def trigger(self) -> None:
        """Run the callback now (once); later calls do nothing. Errors are reported, not raised."""
        with self._lock:
            callback, self._callback = self._callback, None
        if callback is None:
            return
        try:
            callback()
        except Exception as exc:  # a failing stop must not hide the original problem
            print(f"mvp: stopping the {self.name} failed: {exc!r}", file=sys.stderr)
        finally:
            self._unregister()

    def release(self) -> None:
        """Forget the callback without running it (after a clean, explicit stop)."""
        with self._lock:
            self._callback = None
        self._unregister()

    def _unregister(self) -> None:
        with _CHAIN.lock:
            _CHAIN.guards.pop(self._key, None)
        atexit.unregister(self._atexit)
