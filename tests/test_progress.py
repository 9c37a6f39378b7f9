"""Tests of lavahazard.progress: a bar on a terminal, whole lines in a log."""

import io
import sys

import pytest

from lavahazard.progress import PlainProgress, progress_meter


class Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_plain_progress_writes_a_whole_line_per_interval_and_one_at_the_end():
    out, clock = io.StringIO(), Clock()
    p = PlainProgress(3600.0, "demo", "s", interval=60.0, stream=out, clock=clock)
    for _ in range(10):  # 10 updates over 30 s: no line yet
        clock.t += 3.0
        p.update(36.0)
    assert out.getvalue() == ""
    clock.t = 61.0
    p.set_postfix(particles=1200, refresh=False)
    p.update(40.0)
    clock.t = 90.0
    p.update(20.0)  # 29 s after the last line: none
    clock.t = 125.0
    p.close()
    p.close()  # once only
    assert out.getvalue().splitlines() == [
        "demo: 400/3600 s (11%), 61 s elapsed, particles=1200",
        "demo: 420/3600 s (12%), 125 s elapsed, particles=1200",
    ]
    assert "\r" not in out.getvalue()


def test_auto_is_plain_lines_off_a_terminal_and_a_bar_on_one(monkeypatch):
    class Stream(io.StringIO):
        def __init__(self, tty):
            super().__init__()
            self.tty = tty

        def isatty(self):
            return self.tty

    monkeypatch.setattr(sys, "stderr", Stream(False))
    assert isinstance(progress_meter("auto", total=10, desc="d", unit="s"), PlainProgress)
    assert isinstance(progress_meter(True, total=10, desc="d", unit="s"), PlainProgress)
    monkeypatch.setattr(sys, "stderr", Stream(True))
    bar = progress_meter("auto", total=10, desc="d", unit="s")
    assert not isinstance(bar, PlainProgress) and hasattr(bar, "set_postfix")
    bar.close()
    monkeypatch.setattr(sys, "stderr", Stream(False))
    forced = progress_meter("bar", total=10, desc="d", unit="s")
    assert not isinstance(forced, PlainProgress)
    forced.close()
    assert progress_meter(False, total=10, desc="d", unit="s") is None
    assert progress_meter(None, total=10, desc="d", unit="s") is None
    with pytest.raises(ValueError, match="'sometimes'"):
        progress_meter("sometimes", total=10, desc="d", unit="s")
