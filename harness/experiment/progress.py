"""Progress of long steps (a world's first build, a trial) on the terminal or in the log.

`ProgressLine` is the one reporter: on a terminal it rewrites one line in place (`\\r`), at most
every `TTY_EVERY_S`; otherwise (a log file, CI) it logs an INFO line at most every `LOG_EVERY_S`.
It is fed by callbacks of any shape the lower layers offer (`settle`: a report object such as the
pile's settle progress; `trial`: `run_trial`'s `progress(t, duration)`), and, with `heartbeat`,
by a thread that shows the elapsed time while nothing else reports.
"""

from __future__ import annotations

import logging
import sys
import threading
import time
from typing import IO, Any, Optional

log = logging.getLogger(__name__)

TTY_EVERY_S = 0.5
"""Least wall time between two rewrites of the terminal line [s]."""
LOG_EVERY_S = 30.0
"""Least wall time between two progress log lines when stderr is not a terminal [s]."""


def _clock(seconds: float) -> str:
    seconds = max(0, int(round(seconds)))
    return f"{seconds // 60}:{seconds % 60:02d}"


def settle_text(report: Any) -> str:
    """One line of a world build's progress report. Reads the fields a settle report has
    (`at_rest`, `total`, `phase`, `eta_s`) when present; any other report is shown as its text."""
    at_rest, total = getattr(report, "at_rest", None), getattr(report, "total", None)
    if at_rest is None or total is None:
        return str(report)
    text = f"{getattr(report, 'phase', 'settling')} {at_rest}/{total} rocks at rest"
    eta = getattr(report, "eta_s", None)
    return text + (f", about {_clock(eta)} left" if eta is not None else "")


class ProgressLine:
    """A progress line labelled `label` (see the module docstring); use as a context manager."""

    def __init__(self, label: str, stream: Optional[IO] = None, heartbeat: bool = False, tty: Optional[bool] = None):
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.tty = self.stream.isatty() if tty is None else tty
        self.t0 = time.monotonic()
        self._last = -float("inf") if self.tty else self.t0  # a log line only once it has taken a while
        self._width = 0
        self._text = ""
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = None
        if heartbeat:
            self._thread = threading.Thread(target=self._beat, name="progress-heartbeat", daemon=True)
            self._thread.start()

    def __enter__(self) -> "ProgressLine":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def update(self, text: str = "") -> None:
        """Show `text` after the label and the elapsed time (throttled)."""
        with self._lock:
            self._text = text
            now = time.monotonic()
            if now - self._last < (TTY_EVERY_S if self.tty else LOG_EVERY_S):
                return
            self._last = now
            line = f"{self.label}: {_clock(now - self.t0)} elapsed" + (f", {text}" if text else "")
            if self.tty:
                self.stream.write("\r" + line.ljust(self._width))
                self.stream.flush()
                self._width = len(line)
            else:
                log.info("%s", line)

    def settle(self, report: Any) -> None:
        """Callback for a world build's progress reports."""
        self.update(settle_text(report))

    def trial(self, t: float, duration: float) -> None:
        """Callback for `run_trial(progress=...)`: simulated time t of duration [s]."""
        self.update(f"{t:.0f}/{duration:.0f} s simulated ({100 * t / duration:.0f} %)" if duration > 0 else "")

    def _beat(self) -> None:
        while not self._stop.wait(TTY_EVERY_S if self.tty else LOG_EVERY_S):
            self.update(self._text)

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None
        with self._lock:
            if self.tty and self._width:
                self.stream.write("\r" + " " * self._width + "\r")
                self.stream.flush()
                self._width = 0
