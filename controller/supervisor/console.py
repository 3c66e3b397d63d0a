"""Progress on the operator's console: state, phase, action counts, time and an ETA.

On a terminal it is a rich live panel; when stdout is not a terminal (CI, a log file) it is
plain lines, one per state change, phase step, action, fault or operator prompt. It is an
event listener of the supervisor and never changes anything itself.
"""

import sys
import time

from rich.console import Console
from rich.live import Live
from rich.table import Table

from controller.supervisor.states import State

_PLAIN_KINDS = {"state", "phase_enter", "phase_exit", "phase_done", "phase_retry", "action", "error", "refused",
                "confirm_request", "resume", "ignored"}


class ConsoleProgress:
    """Listener for ``Supervisor(listeners=[...])``; ``close()`` ends the live panel."""

    def __init__(self, phases: list[str], *, stream=None, live: bool | None = None):
        self.phases, self.stream = list(phases), stream or sys.stdout
        self.live = self.stream.isatty() if live is None else live
        self.t0 = time.monotonic()
        self.state, self.phase, self.last = State.IDLE.value, "", ""
        self.actions: dict[str, int] = {}
        self.phase_wall: dict[str, float] = {}
        self._phase_t0: float | None = None
        self._live = None
        if self.live:
            self._live = Live(self._panel(), console=Console(file=self.stream), refresh_per_second=4, transient=False)
            self._live.start()

    def __call__(self, event: dict) -> None:
        kind = event["kind"]
        if kind == "state":
            self.state = event["to"]
        elif kind == "phase_enter":
            self.phase, self._phase_t0 = event["phase"], time.monotonic()
        elif kind == "phase_done":
            self.phase_wall[event["phase"]] = time.monotonic() - (self._phase_t0 or self.t0)
        elif kind == "action":
            self.actions[event["phase"]] = self.actions.get(event["phase"], 0) + 1
        elif kind == "resume":
            self.phase_wall.update({p: 0.0 for p in event["completed"]})
        if kind in _PLAIN_KINDS:
            self.last = self._describe(event)
            if self._live is not None:
                self._live.update(self._panel())
            else:
                print(f"[{self._clock()}] {self.last}", file=self.stream, flush=True)

    def eta_s(self) -> float | None:
        """Remaining wall time, from the mean duration of the phases done so far (None: nothing done yet)."""
        measured = [w for w in self.phase_wall.values() if w > 0]
        if not measured:
            return None
        left = len(self.phases) - len(self.phase_wall)
        return left * sum(measured) / len(measured)

    def close(self) -> None:
        if self._live is not None:
            self._live.update(self._panel())
            self._live.stop()
            self._live = None

    def _clock(self) -> str:
        return f"{time.monotonic() - self.t0:7.1f} s"

    def _describe(self, e: dict) -> str:
        kind = e["kind"]
        if kind == "state":
            why = f" ({e['reason']})" if e.get("reason") else ""
            return f"state {e['from']} -> {e['to']}{why}"
        if kind == "phase_enter":
            n = self.phases.index(e["phase"]) + 1 if e["phase"] in self.phases else "?"
            return f"phase {n}/{len(self.phases)} {e['phase']} (attempt {e['attempt']})"
        if kind == "phase_exit":
            err = f": {e['error']}" if e.get("error") else ""
            sim = f" (robot time {e['sim_s']:.1f} s)" if e.get("sim_s") is not None else ""
            return f"phase {e['phase']} {e['outcome']} after {e['wall_s']:.1f} s{sim}, actions {e['actions']}{err}"
        if kind == "action":
            return f"{e['phase']}: {e['action']} #{self.actions.get(e['phase'], 0)}"
        if kind == "confirm_request":
            return f"CONFIRM NEEDED ({e['phase']}): {e['prompt']} -- answer with `confirm`"
        if kind == "refused":
            return f"refused {e['command']}: {e['reason']}"
        if kind == "resume":
            return f"resuming after {', '.join(e['completed'])}"
        if kind == "phase_done":
            return f"phase {e['phase']} recorded as done"
        detail = {k: v for k, v in e.items() if k not in ("seq", "kind")}
        return f"{kind} {detail}"

    def _panel(self) -> Table:
        table = Table(title="visuo-tactile cell", show_header=False, expand=False)
        eta = self.eta_s()
        table.add_row("state", self.state)
        for p in self.phases:
            mark = "done" if p in self.phase_wall else ("running" if p == self.phase else "")
            table.add_row(p, f"{mark} {self.actions.get(p, 0)} actions")
        table.add_row("time", f"{time.monotonic() - self.t0:.1f} s" + (f", ETA ~{eta:.0f} s" if eta else ""))
        table.add_row("last", self.last)
        return table
