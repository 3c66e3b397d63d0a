"""What the supervisor asks of a phase and of the cell's devices, and what it gives a phase.

A phase wires perception, planning and calibration functions to the devices; it holds no
algorithm itself. The supervisor calls ``enter``, ``run`` and ``exit`` in its phase worker
thread, ``exit`` exactly once for every ``enter`` (also on hold, stop, abort and failure).
``run`` writes its outputs through ``ctx.record`` and returns the summary that becomes the
phase's ``done.json``; it calls ``ctx.action(...)`` before every robot action, which records
it and raises ``PhaseInterrupted`` once a hold, stop or abort was asked for.
"""

import threading
from dataclasses import dataclass, field
from typing import Callable, Protocol

from controller.supervisor.run_record import RunRecord
from core.errors import CellError
from drivers.interfaces import Health


class PhaseInterrupted(CellError):
    """The supervisor asked the phase to stop where it is (hold, stop or abort)."""


class Phase(Protocol):
    name: str

    def enter(self, ctx: "PhaseContext") -> None: ...

    def run(self, ctx: "PhaseContext") -> dict: ...

    def exit(self, ctx: "PhaseContext") -> None: ...


class CellDevices(Protocol):
    """The assembled cell as the supervisor sees it (real or simulated, behind SafeArm)."""

    def start(self) -> None:
        """Connect every device (bounded by the devices' own timeouts)."""

    def health(self) -> dict[str, Health]:
        """Every device's health now; cheap, called at the supervisor's watch rate."""

    def stop_motion(self) -> None:
        """Stop every arm at once, straight to its controller."""

    def safe_home(self) -> None:
        """Move the arms to their safe home poses (bounded), after a stop or abort."""

    def recover(self) -> None:
        """Before a resume: reconnect the devices whose health is bad (bounded by their own timeouts)."""

    def close(self) -> None:
        """Disconnect everything and stop owned child processes; idempotent."""

    def sim_time_s(self) -> float | None:
        """The simulated robots' clock (s since the simulated cell started); None on the real cell,
        whose robots run in wall time. The run record gives each phase both."""


@dataclass
class PhaseContext:
    """What a running phase may use: the devices, the run record, earlier phases' summaries."""

    phase: str
    devices: CellDevices
    record: RunRecord
    results: dict[str, dict]
    interrupt: threading.Event
    confirm_gate: "ConfirmGate"
    emit: Callable[..., None]  # the supervisor's: records the event and tells its listeners
    actions: dict[str, int] = field(default_factory=dict)
    attempt: int = 1

    def checkpoint(self) -> None:
        if self.interrupt.is_set():
            raise PhaseInterrupted(f"phase {self.phase} interrupted")

    def action(self, kind: str, **fields) -> None:
        """Record one robot action about to start; raises PhaseInterrupted when asked to stop."""
        self.checkpoint()
        self.actions[kind] = self.actions.get(kind, 0) + 1
        self.emit("action", phase=self.phase, action=kind, **fields)

    def confirm(self, prompt: str, timeout_s: float | None = None) -> None:
        """Wait for an operator's ``confirm``; interrupted by hold, stop or abort."""
        self.confirm_gate.wait(self.phase, prompt, self.interrupt, timeout_s)


class ConfirmGate:
    """One pending operator confirmation at a time; ``confirm()`` comes from the event loop."""

    def __init__(self, on_request: Callable[[str, str], None]):
        self._on_request = on_request
        self._lock = threading.Lock()
        self._pending: threading.Event | None = None
        self.prompt = ""

    @property
    def pending(self) -> bool:
        with self._lock:
            return self._pending is not None

    def wait(self, phase: str, prompt: str, interrupt: threading.Event, timeout_s: float | None) -> None:
        answered = threading.Event()
        with self._lock:
            self._pending, self.prompt = answered, prompt
        self._on_request(phase, prompt)
        try:
            waited = 0.0
            while not answered.wait(0.05):
                waited += 0.05
                if interrupt.is_set():
                    raise PhaseInterrupted(f"phase {phase} interrupted while waiting for: {prompt}")
                if timeout_s is not None and waited >= timeout_s:
                    raise CellError(f"phase {phase}: no operator confirmation within {timeout_s:.0f} s for: {prompt}")
        finally:
            with self._lock:
                self._pending, self.prompt = None, ""

    def confirm(self) -> bool:
        with self._lock:
            if self._pending is None:
                return False
            self._pending.set()
            return True
