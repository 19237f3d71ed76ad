"""The coordinator's stop flag, in a module of its own so that the CLI sets it without importing the trainer."""

import threading

STOP_REQUESTED = threading.Event()
"""Set by the CLI's signal handlers in the coordinator, beside the KeyboardInterrupt they raise: an inline run
checks it at every update, so a stop whose KeyboardInterrupt Python swallowed (one raised while a ``__del__``
ran) still stops the run, with its checkpoint."""
