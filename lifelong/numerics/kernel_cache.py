"""Keep numba's on-disk kernel cache honest about constants imported from other modules.

Numba caches each ``cache=True`` kernel against its own source file and compiles the globals it reads in as
constants; a change in another file is not noticed (numba's documented limitation). Editing, say,
``CAMERA_MIN_PIXELS`` in ``arenas/epuck_body.py`` would leave every later run silently simulating the old camera until
someone deleted the cache. A kernel module calls :func:`forget_if_changed` at its end, naming the modules it takes
constants from; when their contents differ from the ones its cache was built with, its cached kernels are
deleted before anything loads them, and numba compiles them afresh.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path
from types import ModuleType

from numba.core.registry import CPUDispatcher


def forget_if_changed(module: ModuleType, *sources: ModuleType) -> None:
    """Delete ``module``'s cached kernels if the files of ``sources`` changed since they were compiled.

    A source module with a ``SOURCE`` attribute (``lifelong.arenas.epuck_body``: the e-puck's robot file) counts that
    file's contents too. Call it at the end of ``module``, before any kernel runs. A cache directory that cannot
    be written is left alone (nothing could have been cached there either).
    """
    digest = hashlib.sha256()
    for source in sources:
        digest.update(Path(source.__file__).read_bytes())
        data = getattr(source, "SOURCE", None)  # a data file the module reads its constants from (a robot file)
        if data is not None:
            digest.update(Path(data).read_bytes())
    fingerprint = digest.hexdigest()
    stem = Path(module.__file__).stem
    cache_dirs = {Path(kernel._cache._cache_path) for kernel in vars(module).values()
                  if isinstance(kernel, CPUDispatcher) and hasattr(kernel._cache, "_cache_path")}
    for cache_dir in cache_dirs:
        stamp = cache_dir / f"{stem}.constants.sha256"
        try:
            if stamp.exists() and stamp.read_text() == fingerprint:
                continue
            for cached in cache_dir.glob(f"{stem}.*.nb[ic]"):
                cached.unlink(missing_ok=True)
            partial = stamp.with_suffix(f".{os.getpid()}.tmp")
            partial.write_text(fingerprint)
            partial.replace(stamp)
        except OSError:
            continue
