"""The CLI's contract for bad input, as the tests check it: `caveswarm.cli.main` called in this
process (the real entry point, its error handling included), its exit status, its stdout and
stderr, and the files of a folder before and after."""

from __future__ import annotations

import contextlib
import io
import os
from dataclasses import dataclass
from pathlib import Path


@dataclass
class Call:
    code: int
    out: str
    err: str

    def assert_refused(self, *words: str) -> None:
        """Exit 2, one line on stderr (naming each of `words`), no traceback, no usage block."""
        lines = self.err.splitlines()
        assert self.code == 2, (self.code, self.err[-2000:])
        assert len(lines) == 1 and lines[0].strip(), self.err
        assert "Traceback" not in self.err and not lines[0].startswith("Usage:"), self.err
        for w in words:
            assert w in lines[0], (w, lines[0])


def call(*argv: str, cwd: Path | None = None) -> Call:
    """Run `caveswarm ARGV...` in this process; SystemExit gives the status (0 if none)."""
    from caveswarm.cli import main

    out, err = io.StringIO(), io.StringIO()
    old = Path.cwd()
    code = 0
    try:
        if cwd is not None:
            os.chdir(cwd)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                main(list(argv))
            except SystemExit as exc:
                code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            except Exception:  # noqa: BLE001 - a traceback is what the contract forbids
                import traceback

                err.write(traceback.format_exc())
                code = 1
    finally:
        os.chdir(old)
    return Call(code, out.getvalue(), err.getvalue())


def files_under(folder: Path) -> set[str]:
    return {str(p.relative_to(folder)) for p in folder.rglob("*")}
