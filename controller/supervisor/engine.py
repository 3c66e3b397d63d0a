"""The supervisor's engine: one event queue, the PackML transition table, the phase worker.

Every change of state happens in ``run()``'s thread, one event at a time, so transitions
never race: operator commands (``post``), the phase worker's results and the acting
states' completions all arrive as events on the one queue. Between events the loop
watches the devices' health and the running phase's deadline; a fault of either holds
the cell with the reason. Nothing here escalates a state by itself: a held cell waits
for an operator (or, when ``run(hold_exits=True)``, returns Held to its caller).
"""

import queue
import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import Callable

from controller.supervisor.phase import CellDevices, ConfirmGate, Phase, PhaseContext, PhaseInterrupted
from controller.supervisor.run_record import RunRecord
from controller.supervisor.states import ACTING, FINAL, Command, Internal, State, next_state, refusal
from core.errors import CellError, DeviceTimeout, PerceptionError

WATCH_PERIOD_S = 0.05  # health and deadline checks between events: a fault is held within ~0.1 s
SETTLE_TIMEOUT_S = 10.0  # how long a stopping phase worker may take to leave its device call


@dataclass(frozen=True)
class PhasePolicy:
    """How long a phase may run (s, per attempt) and how often a retryable failure is retried."""

    timeout_s: float = 300.0
    retries: int = 1
    retry_on: tuple[type[Exception], ...] = (DeviceTimeout, PerceptionError)


@dataclass
class Reply:
    """The supervisor's answer to a command: accepted, or refused with the reason."""

    accepted: bool
    state: State
    reason: str = ""


@dataclass
class _Pending:
    done: threading.Event = field(default_factory=threading.Event)
    reply: Reply | None = None


class Supervisor:
    """Runs ``phases`` in order on ``devices``, recording everything in ``record``.

    Phases already done in ``record`` (a resumed run) are skipped; their summaries are in
    ``results``. ``listeners`` get every recorded event (console progress, status publishers).
    """

    def __init__(self, phases: list[Phase], devices: CellDevices, record: RunRecord, *,
                 policies: dict[str, PhasePolicy] | None = None, listeners: list[Callable[[dict], None]] = (),
                 on_complete: Callable[["Supervisor"], None] | None = None, watch_period_s: float = WATCH_PERIOD_S,
                 settle_timeout_s: float = SETTLE_TIMEOUT_S):
        self.phases, self.devices, self.record = list(phases), devices, record
        self.policies = policies or {}
        self.listeners, self.on_complete = list(listeners), on_complete
        self.watch_period_s, self.settle_timeout_s = watch_period_s, settle_timeout_s
        self.state = State.IDLE
        self.reason = ""  # why the cell is held, stopped or aborted
        names = [p.name for p in self.phases]
        done = record.completed(names)
        self.results: dict[str, dict] = {name: record.summary_of(name) for name in done}
        self.phase_index = len(done)
        self._queue: queue.Queue = queue.Queue()
        self._interrupt = threading.Event()
        self._worker: threading.Thread | None = None
        self._token = 0  # the current worker's; events of an older one are stale
        self._act_token = 0  # the current acting state's; an SC of an earlier one is stale
        self._deadline: float | None = None
        self.gate = ConfirmGate(lambda phase, prompt: self._emit("confirm_request", phase=phase, prompt=prompt))
        if done:
            self._emit("resume", completed=done)

    # -- the outside: commands -------------------------------------------------------------
    def post(self, command: Command, *, source: str = "console", timeout_s: float = 5.0) -> Reply:
        """Ask for ``command`` (thread-safe); returns the reply from the event loop."""
        pending = _Pending()
        self._queue.put(("command", command, source, pending))
        if not pending.done.wait(timeout_s):
            return Reply(False, self.state, f"the supervisor did not answer within {timeout_s} s")
        return pending.reply

    def post_nowait(self, command: Command, *, source: str) -> None:
        """For signal handlers: queue ``command`` without waiting for the reply."""
        self._queue.put(("command", command, source, None))

    @property
    def current_phase(self) -> str | None:
        return self.phases[self.phase_index].name if self.phase_index < len(self.phases) else None

    # -- the event loop ----------------------------------------------------------------------
    def run(self, *, hold_exits: bool = False, timeout_s: float | None = None) -> State:
        """Handle events until a final state (or Held, with ``hold_exits``); returns that state."""
        end = None if timeout_s is None else time.monotonic() + timeout_s
        while True:
            try:
                self._handle(self._queue.get(timeout=self.watch_period_s))
            except queue.Empty:
                pass
            self._watch()
            if self.state in FINAL or (hold_exits and self.state is State.HELD and self._queue.empty()):
                return self.state
            if end is not None and time.monotonic() > end:
                raise CellError(f"the supervisor did not reach a final state within {timeout_s} s "
                                f"(it is {self.state.value}); abort it")

    def _handle(self, item) -> None:
        kind = item[0]
        if kind == "command":
            _, command, source, pending = item
            reply = self._command(command, source)
            if pending is not None:
                pending.reply = reply
                pending.done.set()
        elif kind == "internal":
            if item[-1] == self._act_token:  # else: the state it completes was left already
                self._transition(item[1], item[2])
        elif item[-1] != self._token:
            return  # from a phase worker that was superseded
        elif kind == "phase_done":
            _, name, summary, _ = item
            self.results[name] = summary
            self.phase_index += 1
            self._deadline = None
            if self.state is State.EXECUTE:
                self._start_phase()
        elif kind == "phase_failed":
            self._deadline = None
            if self.state is State.EXECUTE:
                self._transition(Internal.FAULT, item[1])

    def _command(self, command: Command, source: str) -> Reply:
        self._emit("command", command=command.value, source=source, state=self.state.value)
        if command is Command.CONFIRM:
            if self.gate.confirm():
                return Reply(True, self.state)
            return Reply(False, self.state, refusal(self.state, command))
        if next_state(self.state, command) is None:
            reason = refusal(self.state, command)
            self._emit("refused", command=command.value, source=source, reason=reason)
            return Reply(False, self.state, reason)
        self._transition(command, f"{command.value} by {source}")
        return Reply(True, self.state)

    def _transition(self, event: Command | Internal, reason: str = "") -> None:
        new = next_state(self.state, event)
        if new is None:  # e.g. a fault reported while already holding: recorded, not acted on
            self._emit("ignored", event=event.value, state=self.state.value, reason=reason)
            return
        old, self.state = self.state, new
        if new in (State.HOLDING, State.STOPPING, State.ABORTING):
            self.reason = reason
        self._emit("state", **{"from": old.value, "to": new.value, "event": event.value, "reason": reason})
        self._enter(new)

    # -- state entry -------------------------------------------------------------------------
    def _enter(self, state: State) -> None:
        self._act_token += 1
        if state is State.STARTING:
            self._act(self.devices.start, fault_on_error=True)
        elif state is State.EXECUTE:
            self._start_phase()
        elif state is State.COMPLETING:
            self._act(lambda: self.on_complete and self.on_complete(self))
        elif state is State.HOLDING:
            self._act(self._settle)
        elif state is State.UNHOLDING:
            self._act(self._recover_and_check, fault_on_error=True)
        elif state in (State.STOPPING, State.ABORTING):
            self._act(self._settle_and_home)
        elif state in (State.CLEARING, State.RESETTING):
            self._queue.put(("internal", Internal.SC, "", self._act_token))

    def _act(self, work: Callable[[], None], *, fault_on_error: bool = False) -> None:
        """Run an acting state's work off the loop thread; it ends with SC (or FAULT)."""
        state, token = self.state, self._act_token

        def body():
            try:
                work()
            except Exception as exc:  # noqa: BLE001 - every failure becomes a recorded event
                self._emit("error", state=state.value, error=f"{type(exc).__name__}: {exc}")
                if fault_on_error:
                    self._queue.put(("internal", Internal.FAULT, f"{state.value}: {exc}", token))
                    return
            self._queue.put(("internal", Internal.SC, "", token))

        threading.Thread(target=body, name=f"supervisor-{state.value}", daemon=True).start()

    def _settle(self) -> None:
        """Stop the robots at once and let the phase worker leave its step."""
        self._interrupt.set()
        self.devices.stop_motion()
        worker = self._worker
        if worker is not None:
            worker.join(self.settle_timeout_s)
            if worker.is_alive():
                self._emit("error", state=self.state.value,
                           error=f"phase {self.current_phase} still in a device call after {self.settle_timeout_s} s")

    def _settle_and_home(self) -> None:
        self._settle()
        self.devices.safe_home()

    def _recover_and_check(self) -> None:
        """Unholding: reconnect what is down, then every device must report healthy."""
        if self._worker is not None and self._worker.is_alive():
            raise CellError(f"phase {self.current_phase} has not left its last device call yet; wait and resume")
        self.devices.recover()
        bad = {name: h for name, h in self.devices.health().items() if not h.ok}
        if bad:
            raise CellError("not ready: " + "; ".join(f"{n} {h.state} ({h.detail})" for n, h in bad.items()))
        self._interrupt.clear()

    # -- phases --------------------------------------------------------------------------------
    def _start_phase(self) -> None:
        if self.phase_index >= len(self.phases):
            self._queue.put(("internal", Internal.SC, "", self._act_token))
            return
        phase = self.phases[self.phase_index]
        policy = self.policies.get(phase.name, PhasePolicy())
        self._token += 1
        self._deadline = time.monotonic() + policy.timeout_s * (policy.retries + 1)
        self._worker = threading.Thread(target=self._run_phase, args=(phase, policy, self._token),
                                        name=f"phase-{phase.name}", daemon=True)
        self._worker.start()

    def _run_phase(self, phase: Phase, policy: PhasePolicy, token: int) -> None:
        for attempt in range(1, policy.retries + 2):
            ctx = PhaseContext(phase.name, self.devices, self.record, dict(self.results), self._interrupt,
                               self.gate, self._emit, attempt=attempt)
            t0, sim0 = time.monotonic(), self._sim_time()
            self._emit("phase_enter", phase=phase.name, attempt=attempt)
            outcome, error = "done", None
            try:
                phase.enter(ctx)
                summary = phase.run(ctx)
            except PhaseInterrupted:
                outcome = "interrupted"
            except Exception as exc:  # noqa: BLE001 - a failed phase holds the cell with its reason
                outcome, error = "failed", exc
                if not isinstance(exc, CellError):  # a defect, not a device or safety event: keep its trace
                    self.record.write_log(f"{phase.name}-{attempt}-traceback.txt", traceback.format_exc())
            finally:
                try:
                    phase.exit(ctx)
                except Exception as exc:  # noqa: BLE001
                    self._emit("error", phase=phase.name, error=f"exit: {type(exc).__name__}: {exc}")
                wall_s, sim_s = round(time.monotonic() - t0, 3), _elapsed(sim0, self._sim_time())
                self._emit("phase_exit", phase=phase.name, attempt=attempt, outcome=outcome,
                           wall_s=wall_s, sim_s=sim_s, actions=ctx.actions,
                           **({"error": f"{type(error).__name__}: {error}"} if error else {}))
            if outcome == "done":
                summary = dict(summary or {}, actions=ctx.actions, attempts=attempt, wall_s=wall_s, sim_s=sim_s)
                self.record.mark_done(phase.name, summary)
                self._emit("phase_done", phase=phase.name)
                self._queue.put(("phase_done", phase.name, summary, token))
                return
            if outcome == "interrupted":
                return
            retry = isinstance(error, policy.retry_on) and attempt <= policy.retries and not self._interrupt.is_set()
            if not retry:
                self._queue.put(("phase_failed", f"phase {phase.name} failed: {error}", token))
                return
            self._emit("phase_retry", phase=phase.name, attempt=attempt + 1, error=str(error))

    # -- watching ------------------------------------------------------------------------------
    def _watch(self) -> None:
        if self.state not in (State.EXECUTE, State.UNHOLDING):
            return
        if self._deadline is not None and time.monotonic() > self._deadline:
            self._deadline = None
            policy = self.policies.get(self.current_phase, PhasePolicy())
            self._transition(Internal.FAULT, f"phase {self.current_phase} ran past its timeout "
                                             f"({policy.timeout_s:.0f} s x {policy.retries + 1} attempts)")
            return
        if self.state is State.EXECUTE:
            bad = {name: h for name, h in self.devices.health().items() if not h.ok}
            if bad:
                self._transition(Internal.FAULT, "; ".join(f"{n} {h.state}: {h.detail}" for n, h in bad.items()))

    def _sim_time(self) -> float | None:
        """The devices' simulated robot clock (s), or None on the real cell."""
        return self.devices.sim_time_s()

    def _emit(self, kind: str, **fields) -> None:
        seq = self.record.event(kind, **fields)
        for listener in self.listeners:
            listener({"seq": seq, "kind": kind, **fields})

    @property
    def acting(self) -> bool:
        return self.state in ACTING


def _elapsed(start: float | None, end: float | None) -> float | None:
    """Simulated seconds between two clock readings; None when there is no simulated clock."""
    return None if start is None or end is None else round(end - start, 3)
