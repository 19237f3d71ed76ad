"""The coordinator's stop flag, in a module of its own so that the CLI sets it without importing the trainer."""

import threading
from collections.abc import Iterator
from contextlib import contextmanager

STOP_REQUESTED = threading.Event()
"""Set by the CLI's signal handlers in the coordinator, beside the KeyboardInterrupt they raise: an inline run
checks it at every update, so a stop whose KeyboardInterrupt Python swallowed (one raised while a ``__del__``
ran) still stops the run, with its checkpoint."""

STOPS_ITSELF = threading.Event()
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
