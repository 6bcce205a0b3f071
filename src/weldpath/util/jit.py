"""What Numba's on-disk cache holds: whether a run will compile kernels first.

A run compiles the kernels it uses the first time (about a minute on 2 cores, BENCHMARKS.md
"First run"); later runs load them from the cache in a fraction of that. The CLI says so on a
terminal, so a silent minute is not taken for a hang. ``pip install .`` ships the kernels of
the demo and of a car-body plan compiled (:mod:`weldpath.util.kernel_cache`).
"""

from __future__ import annotations

import logging
from typing import Any

from numba import njit

log = logging.getLogger(__name__)

#: Numba's option that compiles a function without reference counting (``_nrt``).
NO_REFCOUNTS: dict[str, Any] = {"_nrt": False}
#: Decorator of the helpers of a kernel's inner loop that only read and write the arrays they
#: are given. Compiled with reference counting, such a helper increments and decrements the
#: count of every array it is passed, with atomic instructions, on every call, even once
#: inlined: on the biw map those calls took 30 % of the grid search's time, and most of the
#: escape flood's. ``forceinline`` lets LLVM inline it. What it calls is compiled the same way,
#: so it must allocate nothing, nor call anything that does (the compiler refuses: "Only accept
#: returning of array passed into the function as argument").
hot = njit(cache=True, forceinline=True, **NO_REFCOUNTS)


def kernels_cached(*dispatchers: Any) -> bool | None:
    """``True`` when the cache holds compiled code for every one of ``dispatchers`` (Numba
    ``@njit(cache=True)`` functions) for this Numba version and these sources, ``False`` when
    one has none, ``None`` when it cannot tell (a Numba without the cache internals read here:
    ``FunctionCache._cache_file._load_index``, an index whose source stamp must match)."""
    try:
        return all(bool(d._cache._cache_file._load_index()) for d in dispatchers)
    except Exception as exc:  # (internals of Numba: no answer rather than an error)
        log.debug("cannot read Numba's cache index: %s", exc)
        return None
