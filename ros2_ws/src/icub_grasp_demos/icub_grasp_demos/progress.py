"""Progress of a long job: a tqdm bar with ETA on a terminal, plain lines otherwise.

The job's own lines (one per trial, which the tests and logs read) are printed either
way; with a bar they go through it, so that it stays on the last line of the terminal.
The bar is drawn on stderr and only when stderr is a terminal: a log file or a pipe gets
the plain lines alone.
"""

import sys

from tqdm import tqdm


class JobProgress:
    """A count of done items out of total (None: not known beforehand)."""

    def __init__(self, total: int | None, description: str, unit: str = 'trial',
                 stream=None, out=None):
        """stream: where the bar goes (stderr); out: where the lines go (stdout)."""
        self._stream = sys.stderr if stream is None else stream
        self._out = out
        isatty = getattr(self._stream, 'isatty', None)
        self.bar = (tqdm(total=total, desc=description, unit=unit, file=self._stream,
                         dynamic_ncols=True, leave=True)
                    if isatty is not None and isatty() else None)

    def line(self, text: str) -> None:
        """Print one of the job's lines (through the bar when there is one)."""
        out = sys.stdout if self._out is None else self._out
        if self.bar is None:
            print(text, file=out, flush=True)
        else:
            self.bar.write(text, file=out)

    def advance(self, count: int = 1) -> None:
        """Count count more items done."""
        if self.bar is not None:
            self.bar.update(count)

    def close(self) -> None:
        """End the bar (its last state stays on the terminal)."""
        if self.bar is not None:
            self.bar.close()
