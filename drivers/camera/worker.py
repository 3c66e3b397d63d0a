"""The camera process's side of ``drivers.camera.process``: open a frame source, serve grabs.

Protocol over one duplex pipe (the parent is :class:`drivers.camera.process.ProcessCamera`):

    child  -> ("ready", SourceInfo) | ("error", 0, error class names, message)
    parent -> ("grab", seq, timeout_s) | ("close",)
    child  -> ("frame", seq, t_ns, colour, depth, T_base_flange, source_fps)
            | ("timeout", seq, message) | ("error", seq, error class names, message)

A live source (a real camera) is read continuously by a thread here and a grab
returns the first frame captured after the request arrived (live sources stamp
``t_ns`` with ``time.monotonic_ns()``, so this is a comparison of timestamps); a replay is read
frame by frame on request. Errors cross the pipe as class names plus message and
are rebuilt as the nearest cell error on the other side. The child ends by itself
when the parent closes the pipe, sends "close" or dies.
"""

import os
import signal
import threading
import time

from core import errors
from core.errors import CellError, DeviceError, DeviceTimeout
from drivers.camera.health import FrameRateMeter
from drivers.camera.source import EndOfStream, FrameSource

CHILD_IDLE_POLL_S = 0.5  # how often an idle child checks that its parent still lives
LIVE_READ_TIMEOUT_S = 1.0  # one blocking read of a live source inside the child
KNOWN_ERRORS = {c.__name__: c for c in vars(errors).values() if isinstance(c, type) and issubclass(c, CellError)}
KNOWN_ERRORS[EndOfStream.__name__] = EndOfStream


def _error_names(exc: BaseException) -> list[str]:
    return [c.__name__ for c in type(exc).__mro__]


def _error_text(exc: BaseException) -> str:
    return str(exc) if isinstance(exc, CellError) else f"{type(exc).__name__}: {exc}"


def rebuild_error(names: list[str], message: str) -> CellError:
    """The nearest cell error class the child named (DeviceError for foreign exceptions)."""
    cls = next((KNOWN_ERRORS[n] for n in names if n in KNOWN_ERRORS), DeviceError)
    return cls(message)


def describe_exit(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        try:
            return f"killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"killed by signal {-code}"
    return f"exit code {code}"


class _LiveReader:
    """Reads a live source continuously in a thread and keeps only the newest frame."""

    def __init__(self, source: FrameSource):
        self._source = source
        self._cond = threading.Condition()
        self._frame, self._count, self._error = None, 0, None
        self._stop = threading.Event()
        self._meter = FrameRateMeter()
        self._thread = threading.Thread(target=self._run, name="camera-reader", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                frame = self._source.read(LIVE_READ_TIMEOUT_S)
            except DeviceTimeout:
                continue
            except Exception as exc:  # unplugged, driver error: reported to the next grab, reading stops
                with self._cond:
                    self._error = exc
                    self._cond.notify_all()
                return
            with self._cond:
                self._frame, self._count = frame, self._count + 1
                self._meter.add(frame.t_ns)
                self._cond.notify_all()

    def grab(self, seq: int, timeout_s: float) -> tuple:
        asked_ns = time.monotonic_ns()  # live sources stamp frames with this same clock

        def fresh() -> bool:
            return self._frame is not None and self._frame.t_ns >= asked_ns

        with self._cond:
            self._cond.wait_for(lambda: fresh() or self._error is not None, timeout_s)
            if fresh():
                f = self._frame
                return ("frame", seq, f.t_ns, f.colour, f.depth, f.T_base_flange, self._meter.fps())
            if self._error is not None:
                return ("error", seq, _error_names(self._error), _error_text(self._error))
            return ("timeout", seq, f"no new frame within {timeout_s} s ({self._count} frames so far)")

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(LIVE_READ_TIMEOUT_S + 1.0)


def _grab_sequential(source: FrameSource, seq: int, timeout_s: float) -> tuple:
    try:
        f = source.read(timeout_s)
        return ("frame", seq, f.t_ns, f.colour, f.depth, f.T_base_flange, None)
    except DeviceTimeout as exc:
        return ("timeout", seq, str(exc))
    except Exception as exc:
        return ("error", seq, _error_names(exc), _error_text(exc))


def _serve(conn, source: FrameSource, reader: _LiveReader | None, parent_pid: int) -> None:
    while True:
        if not conn.poll(CHILD_IDLE_POLL_S):
            if os.getppid() != parent_pid:  # orphaned: the supervisor is gone
                return
            continue
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg[0] != "grab":
            return
        _, seq, timeout_s = msg
        reply = reader.grab(seq, timeout_s) if reader else _grab_sequential(source, seq, timeout_s)
        try:
            conn.send(reply)
        except (BrokenPipeError, OSError):
            return


def camera_process_main(conn, source: FrameSource) -> None:
    """Entry point of the camera process: open the source, then serve grabs until told to stop."""
    parent_pid = os.getppid()
    try:
        info = source.open()
    except Exception as exc:
        try:
            conn.send(("error", 0, _error_names(exc), _error_text(exc)))
        finally:
            _close_quietly(source)
        return
    conn.send(("ready", info))
    reader = _LiveReader(source) if info.live else None
    try:
        _serve(conn, source, reader, parent_pid)
    finally:
        if reader:
            reader.stop()
        _close_quietly(source)


def _close_quietly(source: FrameSource) -> None:
    try:
        source.close()
    except Exception:  # the process is ending; a failing close must not mask why
        pass
