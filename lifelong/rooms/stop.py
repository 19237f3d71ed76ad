"""The coordinator's stop flag, in a module of its own so that the CLI sets it without importing the trainer."""

import itertools
import threading
from collections.abc import Iterator
from contextlib import contextmanager


class Flag:
    """A flag that a signal handler may set and read. Not a ``threading.Event``: its ``set`` takes a lock, and a
    second signal whose handler ran while the first handler's ``set`` held that lock waited on it forever (a
    double Ctrl-C hung ``lifelong train``, the main thread blocked on a futex in ``Event.set``). Python runs
    handlers between bytecodes, so a plain attribute is safe, and :meth:`request` counts in one C call."""

    def __init__(self) -> None:
        self.clear()

    def set(self) -> None:
        self.request()

    def request(self) -> bool:
        """Set the flag; True if this call was the first since the last :meth:`clear` (atomic: a handler that
        interrupts another between its check and its set cannot make both, or neither, the first)."""
        first = next(self._requests) == 0
        self._set = True
        return first

    def is_set(self) -> bool:
        return self._set

    def clear(self) -> None:
        self._requests, self._set = itertools.count(), False


STOP_REQUESTED = Flag()
"""Set by the CLI's signal handlers in the coordinator, beside the KeyboardInterrupt they raise: an inline run
checks it at every update, so a stop whose KeyboardInterrupt Python swallowed (one raised while a ``__del__``
ran) still stops the run, with its checkpoint."""

STOPS_ITSELF = Flag()
"""Set while the main thread runs a loop that checks :data:`STOP_REQUESTED` itself (inline training, at every
update): the CLI's handlers then only set the flag. A KeyboardInterrupt raised at an arbitrary point can leave
a lock held (one acquired just before it landed: CPython does not guard a ``with`` against it), and the
process then hung on its way out, every thread waiting on a futex."""


@contextmanager
def stops_itself() -> Iterator[None]:
    """Mark the code inside as checking :data:`STOP_REQUESTED` often enough to stop by itself (only in the main
    thread, where signal handlers run)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    STOPS_ITSELF.set()
    try:
        yield
    finally:
        STOPS_ITSELF.clear()
