"""Feedback for long steps, everywhere: a tqdm bar in a terminal; otherwise (pipes, CI, nohup,
notebooks) a log line on stderr every few seconds with what is done, the rate and the time
left. In a Jupyter kernel the lines go into the notebook and to the kernel's own stderr, so
a notebook run headless (`jupyter execute`) reports on its terminal too. Light to import (no numpy): the command line loads it before anything heavy.

    with Progress("simulate", total=300, unit="mission") as bar:
        for ...: bar.update()

`set_verbosity(0)` (`--quiet`) silences it, `2` (`--verbose`) logs every second and
`info()`/`debug()` lines go to stderr at levels 1 and 2. Also SIGTERM handling
(`terminate_like_interrupt`), shared by the command line and sweeps.
"""

from __future__ import annotations

import math
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import IO, Any

__all__ = [
    "Progress",
    "Terminated",
    "debug",
    "info",
    "mission_progress",
    "plan_progress",
    "set_verbosity",
    "terminate_like_interrupt",
    "verbosity",
]

_state = {"verbosity": 1}
# signals the handler of `terminate_like_interrupt` received, until its block is left:
# `Progress.set` raises them again (main thread), since a signal that lands in a finaliser
# (a generator closed by the garbage collector, a __del__) only prints "Exception ignored"
_received: list[int] = []


def set_verbosity(level: int) -> None:
    """0 quiet (errors only), 1 normal, 2 verbose."""
    _state["verbosity"] = level


def verbosity() -> int:
    return _state["verbosity"]


def _interval_s() -> float:
    """Seconds between log lines off a terminal: WSNSIM_PROGRESS_S, else 5 (1 when verbose)."""
    try:
        return float(os.environ["WSNSIM_PROGRESS_S"])
    except (KeyError, ValueError):
        return 1.0 if verbosity() >= 2 else 5.0


def _kernel_stderr(stream: IO[str]) -> int | None:
    """In a Jupyter kernel, whose `sys.stderr` goes into the notebook, the file descriptor of
    the kernel process's own stderr (the terminal of `jupyter execute`), else None."""
    if not type(stream).__module__.startswith("ipykernel."):
        return None
    try:
        return stream.fileno()  # ipykernel: a copy of the process's stderr it redirected
    except (OSError, ValueError):  # no redirection: file descriptor 2 is that stderr
        return sys.__stderr__.fileno() if sys.__stderr__ is not None else None


def _write(stream: IO[str], message: str) -> None:
    """`wsnsim: message` on `stream`; in a Jupyter kernel on its terminal too, so a notebook
    run headless (`jupyter execute`, nbclient) shows its progress where it was started."""
    line = f"wsnsim: {message}\n"
    stream.write(line)
    stream.flush()
    fd = _kernel_stderr(stream)
    if fd is not None:
        try:
            os.write(fd, line.encode(errors="replace"))
        except OSError:  # no terminal left: the notebook has the line
            pass


def info(message: str) -> None:
    """A line on stderr unless quiet."""
    if verbosity() >= 1:
        _write(sys.stderr, message)


def debug(message: str) -> None:
    """A line on stderr when verbose."""
    if verbosity() >= 2:
        _write(sys.stderr, message)


def duration(seconds: float) -> str:
    """`42 s`, `3 min 20 s`, `2 h 05 min`."""
    if not math.isfinite(seconds):
        return "?"
    s = round(seconds)
    if s < 60:
        return f"{max(seconds, 0):.0f} s" if seconds >= 1 else f"{max(seconds, 0):.1f} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """Progress of `done` out of `total` units (`total=None`: open-ended, no time left)."""

    def __init__(
        self,
        desc: str,
        total: float | None = None,
        unit: str = "it",
        stream: IO[str] | None = None,
        leave: bool = True,
    ) -> None:
        self.desc, self.total, self.unit = desc, total, unit
        self.done = 0.0
        self.note = ""
        self.stream = stream if stream is not None else sys.stderr
        self.start = self._last = time.monotonic()
        self._bar: Any = None
        self.enabled = verbosity() >= 1
        if self.enabled and _isatty(self.stream):
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=desc, unit=unit, file=self.stream, leave=leave)

    def update(self, n: float = 1) -> None:
        """`n` more units done (tqdm's signature, so it can be passed as a callback)."""
        self.set(self.done + n)

    def set(self, done: float, total: float | None = None, note: str | None = None) -> None:
        """Absolute progress; optionally a new total and a short note (e.g. `theta=0.61 J`)."""
        if _received and threading.current_thread() is threading.main_thread():
            raise Terminated(_received[0])
        self.done = done
        if total is not None:
            self.total = total
        if note is not None:
            self.note = note
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.total, self._bar.n = self.total, done
            if note is not None:
                self._bar.set_postfix_str(note, refresh=False)
            self._bar.refresh()
            return
        now = time.monotonic()
        if now - self._last >= _interval_s():
            self._last = now
            self._log(self.line(now))

    def line(self, now: float | None = None) -> str:
        """The log line: `simulate: 120/300 missions (40 %), 23.1 missions/s, ~8 s left`."""
        elapsed = (time.monotonic() if now is None else now) - self.start
        rate = self.done / elapsed if elapsed > 0 else math.nan
        units = _plural(self.unit)
        if self.total:
            done = f"{self.done:g}/{self.total:g} {units} ({100 * self.done / self.total:.0f} %)"
            left = (self.total - self.done) / rate if rate > 0 else math.inf
            tail = f", ~{duration(left)} left"
        else:
            done, tail = f"{self.done:g} {units}", f", {duration(elapsed)} so far"
        note = f", {self.note}" if self.note else ""
        return f"{self.desc}: {done}, {rate:.3g} {self.unit}/s{tail}{note}"

    def _log(self, text: str) -> None:
        _write(self.stream, text)

    def close(self, finished: bool = True) -> None:
        """End the bar; the closing log line says `done` only if `finished` (not on an error
        or an interrupt, whose own message follows)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif (
            finished
            and self.enabled
            and self.done
            and time.monotonic() - self.start >= _interval_s()
        ):
            units = _plural(self.unit)
            elapsed = duration(time.monotonic() - self.start)
            note = f", {self.note}" if self.note else ""
            self._log(f"{self.desc}: done, {self.done:g} {units} in {elapsed}{note}")
        self.enabled = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, *exc: object) -> None:
        self.close(finished=exc_type is None)


def _plural(unit: str) -> str:
    return unit if unit in ("it", "B") or unit.endswith("s") else f"{unit}s"


def _isatty(stream: IO[str]) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def plan_progress(scheme: str, total: int) -> Callable[[int, float], None] | None:
    """A `make_plans` progress factory: Algorithm 2's outer iterations (open-ended: the cap
    `total` is a limit, not an estimate) with the current theta. Baselines have none."""
    if scheme != "optimized":
        return None
    bar = Progress(f"plan {scheme} (at most {total} outer iterations)", unit="it", leave=False)

    def update(iteration: int, theta_j: float) -> None:
        bar.set(iteration, note=f"theta={theta_j:.6g} J")
        if iteration >= total:
            bar.close()

    return update


def mission_progress(total: int | None) -> Progress:
    """A bar over simulated missions (`total=None` when the run stops on deaths); pass its
    `update` as `simulate(..., progress=bar.update)`."""
    return Progress("simulate", total=total, unit="mission")


class Terminated(KeyboardInterrupt):
    """SIGTERM (or SIGHUP) received: unwinds like Ctrl-C, so staging folders are removed."""

    def __init__(self, signum: int) -> None:
        # args stay (signum,): SimPy re-raises a process's exception as type(e)(*e.args)
        super().__init__(int(signum))
        self.signum = int(signum)

    def __str__(self) -> str:
        return f"signal {self.signum}"


@contextmanager
def terminate_like_interrupt() -> Iterator[None]:
    """Within the block, SIGTERM and SIGHUP raise `Terminated` (main thread only; else a no-op).

    Further signals of the same kind are ignored while the first unwinds (cleanup is not cut
    short). Signals set to anything but the default (e.g. SIGHUP under nohup) are left alone.
    A signal that lands inside native code calling back into Python may see its exception
    replaced (matplotlib's Agg renderer turns it into ``ValueError: Invalid bounding box``):
    whatever then leaves the block is re-raised as the `Terminated` it stands for. One
    that lands in a finaliser (a weakref callback, a __del__) is swallowed there: it is
    not printed ("Exception ignored ... Traceback"), and the next `Progress` update
    raises it.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        signal.signal(signum, signal.SIG_IGN)
        _received.append(signum)
        raise Terminated(signum)

    previous = {}
    for signum in (signal.SIGTERM, getattr(signal, "SIGHUP", None)):
        if signum is not None and signal.getsignal(signum) is signal.SIG_DFL:
            previous[signum] = signal.signal(signum, handler)
    hook = sys.unraisablehook

    def quiet(unraisable: Any) -> None:
        if not isinstance(unraisable.exc_value, Terminated):
            hook(unraisable)  # a swallowed Terminated is raised again, not printed

    if previous:
        sys.unraisablehook = quiet
    try:
        yield
    except Terminated:
        raise
    except BaseException as err:
        if _received:
            raise Terminated(_received[0]) from err
        raise
    finally:
        for signum, old in previous.items():
            signal.signal(signum, old)
        if previous:
            sys.unraisablehook = hook
            _received.clear()
