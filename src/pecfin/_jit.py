"""The one compiler switch: numba's ``njit``, with a compilation cache that is always valid.

Every physics function is written once and decorated with :data:`jit`. With
``NUMBA_DISABLE_JIT=1`` the same source runs as plain NumPy (the reference implementation,
so run, is the baseline of ``benchmarks/run.py``).

Cache: numba keys a cached function on its own file only, not on the files of the functions
it calls, and writes next to the sources by default (impossible in a read-only install).
Unless the user set NUMBA_CACHE_DIR, pecfin therefore caches in a user directory named by a
hash of all its sources: editing any module gives a fresh cache, and a read-only install works.
"""
import hashlib
import os
import tempfile


def _cache_dir() -> str:
    here = os.path.dirname(os.path.abspath(__file__))
    digest = hashlib.sha1()
    for root, _, files in sorted(os.walk(here)):
        for name in sorted(files):
            if name.endswith(".py"):
                with open(os.path.join(root, name), "rb") as fh:
                    digest.update(name.encode() + fh.read())
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    for candidate in (base, tempfile.gettempdir()):
        path = os.path.join(candidate, "pecfin", f"numba-{digest.hexdigest()[:16]}")
        try:
            os.makedirs(path, exist_ok=True)
            if os.access(path, os.W_OK):
                return path
        except OSError:
            continue
    return ""


if "NUMBA_CACHE_DIR" not in os.environ:
    _dir = _cache_dir()
    if _dir:
        os.environ["NUMBA_CACHE_DIR"] = _dir

import numba  # noqa: E402

if os.environ.get("NUMBA_CACHE_DIR"):
    numba.config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]

#: fast-math flags that keep NaN and inf semantics (the integrator detects divergence by them):
#: FMA contraction, reciprocals, reassociation, signed zeros ignored
FASTMATH = {"contract", "arcp", "reassoc", "nsz"}
jit = numba.njit(cache=True, error_model="numpy", fastmath=FASTMATH)
#: for small helpers of the right-hand side that take arrays: inlined into their caller at
#: numba's IR level, so passing the arrays costs no reference counting
jit_inline = numba.njit(cache=True, error_model="numpy", fastmath=FASTMATH, inline="always")
