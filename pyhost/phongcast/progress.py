"""A progress bar on stderr for work that takes more than a moment: drawn only on a terminal
(and not with --quiet), so logs and pipes get no control characters."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    def __init__(self, total: int, label: str, enabled: bool | None = None,
                 stream: TextIO | None = None, delay: float = 0.0) -> None:
        """stream: sys.stderr as it is now (not as it was when this module was imported) by
        default; delay: draw nothing until this many seconds have passed (quick work stays
        quiet). No stderr (closed before Python started, `2>&-`): nothing is drawn."""
        stream = sys.stderr if stream is None else stream
        self.total, self.label, self.stream, self.delay = max(total, 1), label, stream, delay
        self.enabled = stream is not None and (stream.isatty() if enabled is None else enabled)
        self.drawn = False
        self.done = 0
        self.start = time.perf_counter()

    def step(self, what: str = "") -> None:
        self.done += 1
        elapsed = time.perf_counter() - self.start
        if not self.enabled or elapsed < self.delay:
            return
        self.drawn = True
        width = 28
        filled = round(width * self.done / self.total)
        bar = "#" * filled + "-" * (width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {self.done}/{self.total} {elapsed:5.1f}s "
                          f"{what[:40]:<40}")
        self.stream.flush()

    def close(self) -> None:
        if self.drawn:
            self.stream.write("\n")
            self.stream.flush()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
