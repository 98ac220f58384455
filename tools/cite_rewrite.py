#!/usr/bin/env python3
"""Rewrite citations of the team's former MODEL.md into citations of docs/model.md.

    python tools/cite_rewrite.py ROOT            # rewrite in place, report every change
    python tools/cite_rewrite.py ROOT --check    # report only; exit 1 if anything would change

docs/model.md keeps MODEL.md's numbering as anchors: sections 1-9 (``<a id="s4"></a>``) and
decisions D0-D13 (``<a id="d6"></a>``), so the rewrite is mechanical:

    MODEL.md 4            -> docs/model.md §4
    MODEL.md §5           -> docs/model.md §5
    MODEL.md D6           -> docs/model.md D6
    MODEL.md 2 and D4     -> docs/model.md §2 and D4
    MODEL.md 1, 5, D12    -> docs/model.md §1, §5, D12
    MODEL.md §6 D10       -> docs/model.md §6 D10

In Markdown files, outside code blocks and inline code, a citation becomes a link to the
anchor of its first reference, relative to the file: ``[docs/model.md §8](model.md#s8)``
from docs/, and ``[MODEL.md §8](../MODEL.md)`` likewise. Inside code the plain form is used.

Files: src/**/*.py, src/**/*.toml, docs/**/*.md, and also tests/**/*.py, benchmarks/**/*.py,
README.md (``--only`` restricts to given globs). A mention of MODEL.md that names no section
or decision ("the project's MODEL.md", "departs from MODEL.md"), a number outside 1-9 or a
decision outside D0-D13, or an anchor that ROOT/docs/model.md does not define, is left as
it is and printed as UNMAPPED: those need a person. Exit status: 0, or 1 when something was
unmapped (or, with --check, would change).
"""
from __future__ import annotations

import argparse
import os
import pathlib
import re
import sys

GLOBS = ("src/**/*.py", "src/**/*.toml", "docs/**/*.md",
         "tests/**/*.py", "benchmarks/**/*.py", "README.md")
TARGET = "docs/model.md"
SECTIONS = range(1, 10)
DECISIONS = range(0, 14)

_REF = r"(?:§\s?\d+|D\d+|\d+)(?![\w.]*\d)(?!\w)"
_SEP = r"(?:\s*,\s*|\s+and\s+|\s+)"
#: a citation: MODEL.md (possibly in backticks) and the references that follow it
CITE = re.compile(rf"(?P<tick>`?)MODEL\.md(?P=tick)(?P<refs>\s+{_REF}(?:{_SEP}{_REF})*)?")
#: a Markdown link whose text or target names MODEL.md
LINK = re.compile(r"\[(?P<text>[^\]]*)\]\((?P<target>[^)\s]*MODEL\.md[^)\s]*)\)")
_TOKEN = re.compile(r"§\s?(\d+)|D(\d+)|(\d+)")


class Unmapped(Exception):
    pass


def _map_refs(refs: str, anchors: set | None) -> tuple[str, str]:
    """The references in docs/model.md form and the anchor of the first one."""
    first = []

    def one(m):
        if m.group(2) is not None:
            num, kind = int(m.group(2)), "d"
            ok, text = num in DECISIONS, f"D{num}"
        else:
            num, kind = int(m.group(1) or m.group(3)), "s"
            ok, text = num in SECTIONS, f"§{num}"
        anchor = f"{kind}{num}"
        if not ok:
            raise Unmapped(f"no {'decision' if kind == 'd' else 'section'} {m.group(0)!r}")
        if anchors is not None and anchor not in anchors:
            raise Unmapped(f"{TARGET} has no anchor {anchor!r}")
        first.append(anchor)
        return text

    return _TOKEN.sub(one, refs), first[0]


def _anchors(root: pathlib.Path) -> set | None:
    path = root / TARGET
    if not path.exists():
        return None
    return set(re.findall(r'<a id="([^"]+)"></a>', path.read_text(encoding="utf-8")))


def _rel_target(path: pathlib.Path, root: pathlib.Path) -> str:
    return pathlib.PurePosixPath(os.path.relpath(root / TARGET, path.parent)).as_posix()


def _code_spans(line: str) -> list[tuple[int, int]]:
    return [m.span() for m in re.finditer(r"`[^`]*`", line)]


def rewrite_text(text: str, path: pathlib.Path, root: pathlib.Path, anchors, report) -> str:
    markdown = path.suffix == ".md"
    rel = _rel_target(path, root) if markdown else None
    out, fence = [], False
    for lineno, line in enumerate(text.splitlines(keepends=True), 1):
        where = f"{path.relative_to(root)}:{lineno}"
        if markdown and line.lstrip().startswith("```"):
            fence = not fence
            out.append(line)
            continue
        linkify = markdown and not fence

        def link(m):
            cm = CITE.search(m.group("text"))
            if cm is None or not cm.group("refs"):
                report.unmapped(where, m.group(0))
                return m.group(0)
            try:
                refs, anchor = _map_refs(cm.group("refs"), anchors)
            except Unmapped as exc:
                report.unmapped(where, f"{m.group(0)} ({exc})")
                return m.group(0)
            new_text = m.group("text")[:cm.start()] + f"{TARGET} {refs.strip()}" + \
                m.group("text")[cm.end():]
            return f"[{new_text}]({rel}#{anchor})"

        def cite(m):
            if m.group("refs") is None:
                report.unmapped(where, _context(m.string, m))
                return m.group(0)
            try:
                refs, anchor = _map_refs(m.group("refs"), anchors)
            except Unmapped as exc:
                report.unmapped(where, f"{_context(m.string, m)} ({exc})")
                return m.group(0)
            lead = m.group("refs")[:len(m.group("refs")) - len(m.group("refs").lstrip())]
            inside_code = any(a <= m.start() < b for a, b in _code_spans(m.string))
            if linkify and not inside_code and not m.group("tick"):
                return f"[{TARGET}{lead}{refs.lstrip()}]({rel}#{anchor})"
            return f"{m.group('tick')}{TARGET}{m.group('tick')}{lead}{refs.lstrip()}"

        if linkify:
            # links naming MODEL.md are rewritten whole (or left whole); the text between
            # them is rewritten citation by citation
            pieces, pos = [], 0
            for lm in LINK.finditer(line):
                pieces.append(CITE.sub(cite, line[pos:lm.start()]))
                pieces.append(link(lm))
                pos = lm.end()
            pieces.append(CITE.sub(cite, line[pos:]))
            new = "".join(pieces)
        else:
            new = CITE.sub(cite, line)
        if new != line:
            report.changed(where, line.strip(), new.strip())
        out.append(new)
    return "".join(out)


def _context(line: str, m) -> str:
    a, b = max(0, m.start() - 30), min(len(line), m.end() + 30)
    return line[a:b].strip()


class Report:
    def __init__(self):
        self.changes, self.unmapped_ = [], []

    def changed(self, where, old, new):
        self.changes.append((where, old, new))

    def unmapped(self, where, what):
        self.unmapped_.append((where, what))


def files(root: pathlib.Path, globs) -> list[pathlib.Path]:
    seen = []
    for g in globs:
        for p in sorted(root.glob(g)):
            if p.is_file() and p not in seen and p.resolve() != pathlib.Path(__file__).resolve():
                seen.append(p)
    return seen


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("root", type=pathlib.Path, help="repository root")
    ap.add_argument("--check", action="store_true", help="report only, write nothing")
    ap.add_argument("--only", nargs="+", metavar="GLOB", help=f"globs (default: {' '.join(GLOBS)})")
    args = ap.parse_args(argv)
    root = args.root.resolve()
    anchors = _anchors(root)
    if anchors is None:
        print(f"note: {root / TARGET} not found: anchors not checked", file=sys.stderr)
    report = Report()
    for path in files(root, args.only or GLOBS):
        text = path.read_text(encoding="utf-8")
        if "MODEL.md" not in text:
            continue
        new = rewrite_text(text, path, root, anchors, report)
        if new != text and not args.check:
            path.write_text(new, encoding="utf-8")
    for where, old, new in report.changes:
        print(f"{where}: {old}\n    -> {new}")
    for where, what in report.unmapped_:
        print(f"UNMAPPED {where}: {what}")
    print(f"{len(report.changes)} lines {'to rewrite' if args.check else 'rewritten'}, "
          f"{len(report.unmapped_)} unmapped", file=sys.stderr)
    return 1 if report.unmapped_ or (args.check and report.changes) else 0


if __name__ == "__main__":
    sys.exit(main())
