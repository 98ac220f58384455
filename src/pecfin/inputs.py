"""Reading the files a user names: regular files only, of bounded size, as one clear error.

A config, a profile or a data file is a few kilobytes; ``/dev/zero``, a FIFO or a directory
given by mistake must not hang or exhaust memory. Every reader in pecfin opens user files
through :func:`read_user_file` (or, for a sweep's points, which may be long and are streamed,
:func:`check_regular_file`).
"""
from __future__ import annotations

import os
import stat

from pecfin.errors import ConfigError

#: the largest input file pecfin reads [bytes]: far above any config, profile or data table
MAX_INPUT_BYTES = 64 * 2 ** 20


def check_regular_file(path, what: str, kind: str = "file") -> os.stat_result:
    """The file's stat, or a ConfigError if ``path`` is missing or not a regular file (a FIFO
    would block a reader, a device never end)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise ConfigError(what, str(path), f"an existing {kind}") from None
    except OSError as exc:
        raise ConfigError(what, str(path), f"a readable {kind} ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        kind_found = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ConfigError(what, str(path), f"a regular file, {kind} ({kind_found})")
    return st


def read_user_file(path, what: str, kind: str = "file", max_bytes: int = MAX_INPUT_BYTES):
    """The text of the file at ``path`` (UTF-8); ConfigError naming
    ``what`` (e.g. 'config', 'data') and the ``kind`` of file expected ('TOML file') if it
    is missing, not a regular file, too large or unreadable."""
    st = check_regular_file(path, what, kind)
    if st.st_size > max_bytes:
        raise ConfigError(what, str(path), f"a file of at most {max_bytes // 2 ** 20} MiB "
                          f"(it has {st.st_size / 2 ** 20:.0f} MiB)")
    try:
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ConfigError(what, str(path), f"a readable file ({exc.strerror})") from None
    if len(data) > max_bytes:
        raise ConfigError(what, str(path), f"a file of at most {max_bytes // 2 ** 20} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(what, str(path), f"a UTF-8 text file ({exc.reason} at byte "
                          f"{exc.start})") from None
