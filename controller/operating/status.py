"""The cell's status on ``cell/<id>/status``: a supervisor listener that publishes one JSON status
per recorded event (and per change of device health), numbered gap-free by its own ``seq``, and
answers a late joiner's query with the newest one.

Publications use congestion control DROP: a slow or stuck viewer must never slow the supervisor.
A viewer that sees ``seq`` jump knows how many it missed and can ask for the current status.
"""

import json
import threading
from datetime import datetime, timezone

import zenoh

from controller.operating.keys import STATUS_SCHEMA, status_key
from controller.supervisor.run_record import to_json

_ERROR_KINDS = {"error", "phase_retry"}


class StatusPublisher:
    """``Supervisor(listeners=[...])`` member; ``close()`` undeclares its publisher and queryable."""

    def __init__(self, session: zenoh.Session, cell_id: str, supervisor):
        self.cell_id, self.sup = cell_id, supervisor
        self.key = status_key(cell_id)
        self._lock = threading.Lock()
        self.seq = 0
        self.last_error: str | None = None
        self.actions: dict[str, dict[str, int]] = {}
        self.health: dict[str, dict] = {}
        self.latest: dict | None = None
        self._latest_payload = ""
        self._pub = session.declare_publisher(self.key, encoding=zenoh.Encoding.APPLICATION_JSON,
                                              congestion_control=zenoh.CongestionControl.DROP)
        self._queryable = session.declare_queryable(self.key, self._answer)

    # -- inputs -----------------------------------------------------------------------------
    def __call__(self, event: dict) -> None:
        self.publish({"seq": event["seq"], "kind": event["kind"]}, lambda: self._note(event))

    def _note(self, event: dict) -> None:
        kind = event["kind"]
        if kind == "action":
            per_phase = self.actions.setdefault(event["phase"], {})
            per_phase[event["action"]] = per_phase.get(event["action"], 0) + 1
        elif kind in _ERROR_KINDS:
            self.last_error = event.get("error") or ""
        elif kind == "phase_exit" and event.get("error"):
            self.last_error = event["error"]
        elif kind == "state" and event.get("event") == "fault":
            self.last_error = event["reason"]

    def health_changed(self, health: dict[str, dict]) -> None:
        """From the health watch: publish when any device's health differs from the last status."""
        with self._lock:
            if health == self.health:
                return
        self.publish({"seq": None, "kind": "health"}, lambda: setattr(self, "health", health))

    # -- outputs ----------------------------------------------------------------------------
    def publish(self, trigger: dict, update=None) -> dict:
        """Apply ``update`` (a change of what the status says), number and send one status."""
        with self._lock:  # listeners run in several threads: one numbering, in publication order
            if update is not None:
                update()
            self.seq += 1
            status = self._status(trigger)
            self.latest, self._latest_payload = status, to_json(status)
            self._pub.put(self._latest_payload)
            return status

    def _status(self, trigger: dict) -> dict:
        sup = self.sup
        names = [p.name for p in sup.phases]
        done = [n for n in names if n in sup.results]
        phase = sup.current_phase
        return {
            "schema": STATUS_SCHEMA,
            "cell": self.cell_id,
            "run": sup.record.path.name,
            "seq": self.seq,
            "t_wall": datetime.now(timezone.utc).isoformat(timespec="milliseconds"),
            "state": sup.state.value,
            "reason": sup.reason,
            "phase": phase,
            "progress": {"phases": names, "done": done, "fraction": round(len(done) / len(names), 3) if names else 1.0,
                         "actions": dict(self.actions.get(phase, {})) if phase else {}},
            "confirm": sup.gate.prompt if sup.gate.pending else None,
            "last_error": self.last_error,
            "health": self.health,
            "event": trigger,
        }

    def _answer(self, query: zenoh.Query) -> None:
        with self._lock:
            payload = self._latest_payload
        query.reply(self.key, payload or self._empty())

    def _empty(self) -> str:
        return json.dumps({"schema": STATUS_SCHEMA, "cell": self.cell_id, "seq": 0, "state": self.sup.state.value})

    def close(self) -> None:
        self._queryable.undeclare()
        self._pub.undeclare()
