"""A sweep's progress on stderr: a bar on a terminal, a plain line now and then
otherwise."""

from __future__ import annotations

import sys
import time


class Progress:
    """Runs done, rate and ETA: a tqdm bar on a terminal, a plain line every
    ``every`` seconds (and at the end) otherwise."""

    def __init__(self, total: int, initial: int = 0, *, enabled: bool = True,
                 stream=None, every: float = 10.0, retry: int = 0) -> None:
        self.total, self.done, self.initial = total, initial, initial
        self.stream = stream or sys.stderr
        self.enabled = enabled
        self.every = every
        self.start = self.last = time.monotonic()
        self.bar = None
        self._closed = False
        if enabled and getattr(self.stream, "isatty", lambda: False)():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=initial, unit="run", desc="sweep",
                            file=self.stream, dynamic_ncols=True, smoothing=0.05)
        elif enabled and (initial or retry):
            again = f", {retry} failed runs to run again" if retry else ""
            self._print(f"sweep: resuming, {initial} of {total} runs already done{again}")

    def note(self, line: str) -> None:
        """A line of its own (above the bar on a terminal)."""
        if self.bar is not None:
            self.bar.write(line, file=self.stream)
        elif self.enabled:
            self._print(line)

    def update(self) -> None:
        self.done += 1
        if self.bar is not None:
            self.bar.update()
            return
        now = time.monotonic()
        if self.enabled and now - self.last >= self.every and self.done < self.total:
            self.last = now
            self._print(self._line(now))

    def _line(self, now: float) -> str:
        new = self.done - self.initial
        rate = new / (now - self.start) if now > self.start else 0.0
        left = self.total - self.done
        eta = f", ETA {_duration(left / rate)}" if rate > 0 and left else ""
        return (f"sweep: {self.done}/{self.total} runs ({100 * self.done / self.total:.0f}%), "
                f"{rate:.2f} runs/s{eta}")

    def _print(self, line: str) -> None:
        print(line, file=self.stream, flush=True)

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            now = time.monotonic()
            self._print(self._line(now) + f" in {_duration(now - self.start)}")


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m{s:02d}s" if h else f"{m}m{s:02d}s" if m else f"{s}s"
