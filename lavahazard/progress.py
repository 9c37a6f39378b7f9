"""Progress of a long run: a bar on a terminal, a plain line now and then in a log.

A tqdm bar redraws itself with carriage returns, which a batch log (SLURM, ``nohup``, CI)
stores as one ever-growing line. :func:`progress_meter` therefore chooses: a bar when
stderr is a terminal (or when asked for), otherwise a :class:`PlainProgress` that writes
one complete line every :data:`LINE_INTERVAL_S` seconds and one at the end. Both offer
the part of tqdm's interface the runs use: ``n``, ``update``, ``set_postfix``, ``close``.
"""

from __future__ import annotations

import sys
import time

__all__ = ["LINE_INTERVAL_S", "MODES", "PlainProgress", "progress_meter"]

#: Seconds between two plain progress lines.
LINE_INTERVAL_S = 60.0
#: ``"auto"``: a bar on a terminal, plain lines otherwise; ``"bar"``; ``"lines"``.
MODES = ("auto", "bar", "lines")


class PlainProgress:
    """Progress written as whole lines to a stream, at most one every ``interval`` seconds.

    Parameters
    ----------
    total : float
        The amount of work (simulated seconds, members, frames).
    desc : str
        What runs (the run's name), at the start of each line.
    unit : str
        Unit of ``total`` ("s", "member", "frame").
    interval : float
        Seconds between lines; a line is also written by :meth:`close`.
    stream : file-like, optional
        Where the lines go; default ``sys.stderr``.
    clock : callable, optional
        Monotonic clock in seconds (tests give their own); default :func:`time.monotonic`.
    initial : float
        Work already done at the start (a resumed ensemble).
    """

    def __init__(
        self,
        total,
        desc,
        unit,
        *,
        interval=LINE_INTERVAL_S,
        stream=None,
        clock=time.monotonic,
        initial=0.0,
    ):
        self.total = float(total)
        self.desc = desc
        self.unit = unit
        self.interval = float(interval)
        self.stream = stream if stream is not None else sys.stderr
        self.clock = clock
        self.n = initial
        self.postfix: dict[str, object] = {}
        self._start = clock()
        self._last = self._start
        self._closed = False

    def update(self, n=1):
        """Add ``n`` to the work done; write a line if ``interval`` has passed since the last."""
        self.n += n
        now = self.clock()
        if now - self._last >= self.interval:
            self._write(now)

    def set_postfix(self, refresh=True, **values):
        """Set the ``key=value`` pairs shown at the end of each line."""
        self.postfix = dict(values)

    def close(self):
        """Write the final line (once)."""
        if not self._closed:
            self._closed = True
            self._write(self.clock())

    def _write(self, now):
        self._last = now
        share = f" ({100.0 * self.n / self.total:.0f}%)" if self.total > 0 else ""
        extra = "".join(f", {k}={v}" for k, v in self.postfix.items())
        self.stream.write(
            f"{self.desc}: {self.n:.0f}/{self.total:.0f} {self.unit}{share}, "
            f"{now - self._start:.0f} s elapsed{extra}\n"
        )
        self.stream.flush()


def progress_meter(mode, *, total, desc, unit, initial=0.0, bar_format=None):
    """Return a progress meter for ``mode``, or None when there is none to show.

    Parameters
    ----------
    mode : bool, str or None
        False or None: no meter. True or ``"auto"``: a tqdm bar when stderr is a terminal,
        else a :class:`PlainProgress`. ``"bar"``: always a bar. ``"lines"``: always lines.
    total, desc, unit : float, str, str
        As in :class:`PlainProgress`.
    initial : float
        Work already done.
    bar_format : str, optional
        tqdm's ``bar_format`` for the bar.

    Returns
    -------
    tqdm.tqdm or PlainProgress or None

    Raises
    ------
    ValueError
        If ``mode`` is not one of these.
    """
    if mode is None or mode is False:
        return None
    if mode is True:
        mode = "auto"
    if mode not in MODES:
        raise ValueError(f"progress must be a bool or one of {', '.join(MODES)}, got {mode!r}")
    if mode == "auto":
        isatty = getattr(sys.stderr, "isatty", None)
        mode = "bar" if isatty is not None and isatty() else "lines"
    if mode == "lines":
        return PlainProgress(total, desc, unit, initial=initial)
    from tqdm.auto import tqdm

    kwargs = {"bar_format": bar_format} if bar_format else {"dynamic_ncols": True}
    return tqdm(total=total, initial=initial, desc=desc, unit=unit, **kwargs)
