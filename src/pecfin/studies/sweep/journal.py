"""The journal of a sweep: append-only JSON lines next to the output (``OUT.journal.jsonl``),
a header with the sweep definition, then one line per finished point, written straight to
the OS and fsynced often, so that an interrupted sweep can resume. Also the atomic writes of
the final files."""
from __future__ import annotations

import contextlib
import datetime
import json
import os
import tempfile
import time
from pathlib import Path

from pecfin.errors import ConfigError

#: the journal of ``OUT`` is ``OUT + JOURNAL_SUFFIX``
JOURNAL_SUFFIX = ".journal.jsonl"
JOURNAL_FORMAT = 1
#: the journal is written line by line (a killed process loses nothing) and fsynced at most
#: this often [s] and when the sweep ends or stops (a power cut loses at most this much work)
FSYNC_INTERVAL = 0.2


def journal_path(out) -> Path:
    """Where the journal of output file ``out`` lives."""
    return Path(str(out) + JOURNAL_SUFFIX)


def _fsync_dir(path: Path) -> None:
    if os.name != "posix":
        return
    with contextlib.suppress(OSError):
        fd = os.open(str(path), os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` so that it holds either the old or the whole new content."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=str(path.parent))
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def _lock(fd: int, path: Path) -> None:
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows: no advisory lock
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise ConfigError("--out", str(path), "an output no other sweep is writing (its journal "
                          "is locked by a running pecfin sweep)") from None


class Journal:
    """Append-only JSON lines: a header with the sweep definition, then one line per point."""

    def __init__(self, path: Path, fd: int):
        self.path, self.fd, self.synced = path, fd, time.monotonic()

    @classmethod
    def create(cls, path: Path, plan, command: str) -> "Journal":
        """A new journal at ``path`` for ``plan`` (a :class:`~.plan.Plan`), locked."""
        from pecfin import __version__
        header = {"pecfin_sweep_journal": JOURNAL_FORMAT, "hash": plan.hash,
                  "pecfin_version": __version__, "created": now(), "command": command,
                  "points": plan.n, "definition": plan.definition}
        atomic_write(path, (json.dumps(header) + "\n").encode())
        fd = os.open(str(path), os.O_WRONLY | os.O_APPEND)
        _lock(fd, path)
        return cls(path, fd)

    @classmethod
    def open(cls, path: Path, plan) -> tuple["Journal", dict, dict]:
        """The journal at ``path`` (which must match ``plan``), its header and its records by
        index. A last line cut short by a crash is dropped (that point runs again)."""
        fd = os.open(str(path), os.O_RDWR | os.O_APPEND)
        _lock(fd, path)
        try:
            with open(path, "rb") as fh:
                data = fh.read()
            lines = data.split(b"\n")
            tail = lines.pop()  # b"" when the file ends with a newline
            try:
                header = json.loads(lines[0]) if lines else None
            except ValueError:
                header = None
            if not isinstance(header, dict) or header.get("pecfin_sweep_journal") != JOURNAL_FORMAT:
                raise ConfigError("--resume", str(path), "a pecfin sweep journal (its first line "
                                  "is not a sweep header); delete it to start over")
            diff = plan.differences(header.get("definition") or {})
            if diff:
                raise ConfigError("--resume", str(path), "the journal belongs to a different "
                                  f"sweep (it differs in: {', '.join(diff)}); resume with the "
                                  "original options, or choose another --out, or delete the "
                                  "journal to start over")
            records, bad = {}, None
            for lineno, raw in enumerate(lines[1:], 2):
                try:
                    rec = json.loads(raw)
                    i = rec["i"]
                    ok = isinstance(i, int) and 0 <= i < plan.n and rec["values"] == plan.values(i)
                except (ValueError, KeyError, TypeError):
                    ok = False
                if not ok:
                    bad = bad or lineno
                    continue
                if bad is not None:
                    raise ConfigError("--resume", f"{path}:{bad}", "a valid journal line; the "
                                      "journal is damaged - delete it to start over")
                records.setdefault(i, rec)
            if bad is not None:  # only the last lines are bad: torn by a crash, run them again
                tail = b"\n".join(lines[bad - 1:]) + b"\n" + tail
            if tail:
                os.ftruncate(fd, len(data) - len(tail))
                os.fsync(fd)
        except BaseException:
            os.close(fd)
            raise
        return cls(path, fd), header, records

    def append(self, line: str) -> None:
        data = line.encode()
        while data:  # straight to the OS: survives the death of this process
            n = os.write(self.fd, data)
            data = data[n:]
        if time.monotonic() - self.synced >= FSYNC_INTERVAL:
            self.sync()

    def sync(self) -> None:
        os.fsync(self.fd)
        self.synced = time.monotonic()

    def close(self) -> None:
        if self.fd is not None:
            with contextlib.suppress(OSError):
                os.fsync(self.fd)
            with contextlib.suppress(OSError):
                os.close(self.fd)
            self.fd = None

    def remove(self) -> None:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(self.path)
        self.close()
        _fsync_dir(self.path.parent)


def now() -> str:
    """The time in UTC, ISO 8601 to the second."""
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
