"""Operator commands as Zenoh queryables: ``cell/<id>/cmd/<command>`` -> the supervisor's reply.

Every command goes through ``Supervisor.post`` (the one event queue), so a remote command is
handled exactly like one typed at the supervisor's terminal: accepted, or refused with the
reason the transition table gives. Each query is answered from its own short-lived thread:
``post`` waits for the event loop, and a Zenoh callback thread must not be held that long.

Request payload (optional JSON): ``{"source": "who asks"}``. Reply (JSON, docs/operating.md):
``{"schema", "command", "accepted", "state", "reason", "source"}``.
"""

import json
import threading

import zenoh

from controller.operating.keys import REPLY_SCHEMA, command_key, command_of
from controller.supervisor.states import Command

POST_TIMEOUT_S = 2.0  # the event loop answers in milliseconds; longer means it is not running


def reply_payload(command: str, accepted: bool, state: str, reason: str, source: str) -> str:
    return json.dumps({"schema": REPLY_SCHEMA, "command": command, "accepted": accepted, "state": state,
                       "reason": reason, "source": source})


def request_source(query: zenoh.Query) -> str:
    """Who asks, from the request's ``source`` (a station names itself); 'zenoh' when it does not."""
    try:
        body = json.loads(query.payload.to_bytes()) if query.payload is not None else {}
    except ValueError:
        body = {}
    source = body.get("source") if isinstance(body, dict) else None
    return f"zenoh:{source}" if isinstance(source, str) and source else "zenoh"


class CommandServer:
    """Declares the command queryables on ``session`` for ``supervisor``; ``close()`` undeclares them."""

    def __init__(self, session: zenoh.Session, cell_id: str, supervisor, *, post_timeout_s: float = POST_TIMEOUT_S):
        self.sup, self.post_timeout_s = supervisor, post_timeout_s
        self._queryable = session.declare_queryable(command_key(cell_id), self._on_query)

    def _on_query(self, query: zenoh.Query) -> None:
        threading.Thread(target=self._answer, args=(query,), name="operating-command", daemon=True).start()

    def _answer(self, query: zenoh.Query) -> None:
        word, source = command_of(str(query.key_expr)), request_source(query)
        try:
            command = Command(word)
        except ValueError:
            known = ", ".join(c.value for c in Command)
            payload = reply_payload(word, False, self.sup.state.value, f"unknown command {word!r}; use one of: {known}",
                                    source)
        else:
            reply = self.sup.post(command, source=source, timeout_s=self.post_timeout_s)
            payload = reply_payload(word, reply.accepted, reply.state.value, reply.reason, source)
        query.reply(query.key_expr, payload)

    def close(self) -> None:
        self._queryable.undeclare()
