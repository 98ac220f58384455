"""The one compiler switch: numba's ``njit`` with a cache that works on read-only installs.

Every physics function is written once, as NumPy array code, and decorated with :data:`jit`.
With ``NUMBA_DISABLE_JIT=1`` the same source runs as plain vectorised NumPy, which is the
baseline of ``benchmarks/run.py``.
"""
import os
import tempfile

if "NUMBA_CACHE_DIR" not in os.environ:
    _here = os.path.dirname(os.path.abspath(__file__))
    if not os.access(_here, os.W_OK):
        _base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        if not os.access(os.path.dirname(_base) if not os.path.isdir(_base) else _base, os.W_OK):
            _base = tempfile.gettempdir()
        os.environ["NUMBA_CACHE_DIR"] = os.path.join(_base, "pecfin-numba")

import numba  # noqa: E402

jit = numba.njit(cache=True, fastmath=False, error_model="numpy")
