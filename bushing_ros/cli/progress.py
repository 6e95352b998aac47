"""Progress bars on a terminal only: quiet when stderr is not a TTY or CI is set."""

import os
import sys


def wanted() -> bool:
    return sys.stderr.isatty() and os.environ.get("CI", "").lower() not in ("1", "true", "yes")


class Progress:
    """`with Progress(total, "writing") as step: step(n)`; a no-op when not wanted()."""

    def __init__(self, total: int, desc: str, unit: str = "sample"):
        self._bar = None
        if wanted():
            try:
                from tqdm import tqdm

                self._bar = tqdm(total=total, desc=desc, unit=unit, unit_scale=True,
                                 file=sys.stderr, leave=False)
            except ImportError:
                self._bar = None

    def __call__(self, n: int):
        if self._bar is not None:
            self._bar.update(n)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._bar is not None:
            self._bar.close()
