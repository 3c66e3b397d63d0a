"""A station's side of the operating session: send a command and get the supervisor's reply, read
the current status, follow the status and the liveliness tokens (``cell status|hold|...``)."""

import json
import time
from dataclasses import dataclass
from typing import Callable

import zenoh

from controller.operating.keys import alive_key, command_key, status_key
from controller.operating.session import open_client
from core.errors import CellError, DeviceTimeout
from drivers.zenoh_config import TlsFiles

RETRY_PACE_S = 0.05  # between attempts while the supervisor's queryables are not known yet


@dataclass
class CommandReply:
    """The supervisor's answer; ``latency_s``: from sending the query to its reply (s)."""

    command: str
    accepted: bool
    state: str
    reason: str
    latency_s: float


class CellClient:
    """One connected station session for the cell ``cell_id`` behind ``endpoint``."""

    def __init__(self, endpoint: str, cell_id: str, tls: TlsFiles | None = None, *, connect_timeout_s: float = 2.0):
        self.endpoint, self.cell_id = endpoint, cell_id
        self.session = open_client(endpoint, tls, timeout_s=connect_timeout_s)
        self._subscriptions: list = []

    def command(self, word: str, *, source: str = "station", timeout_s: float = 2.0) -> CommandReply:
        """Send ``word``; the reply, accepted or refused. Raises when nobody answers within ``timeout_s``."""
        key, payload = command_key(self.cell_id, word), json.dumps({"source": source})
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            t0 = time.monotonic()
            for reply in self.session.get(key, payload=payload, timeout=left):
                if reply.ok is not None:
                    body = json.loads(reply.ok.payload.to_bytes())
                    return CommandReply(body["command"], body["accepted"], body["state"], body["reason"],
                                        time.monotonic() - t0)
            if time.monotonic() - t0 >= left * 0.9:
                break  # a queryable matched and did not answer in time: do not send it twice
            time.sleep(RETRY_PACE_S)  # no queryable known yet (declarations still propagating)
        if self.status(timeout_s=0.5) is not None:
            raise CellError(f"`{word}` got no reply although the status is readable: the cell's access control "
                            "lets only operator certificates send commands (this one may only watch); "
                            "use an operator's certificate from `cell certs`")
        raise DeviceTimeout(f"`{word}`: no supervisor of cell {self.cell_id!r} answered at {self.endpoint} within "
                            f"{timeout_s} s; check --cell and --endpoint (operating.cell_id / operating.listen)")

    def status(self, *, timeout_s: float = 1.0) -> dict | None:
        """The current status (the supervisor's newest), or None when nobody answers."""
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            t0 = time.monotonic()
            for reply in self.session.get(status_key(self.cell_id), timeout=left):
                if reply.ok is not None:
                    return json.loads(reply.ok.payload.to_bytes())
            if time.monotonic() - t0 >= left * 0.9:
                return None
            time.sleep(RETRY_PACE_S)
        return None

    def follow(self, on_status: Callable[[dict], None], on_alive: Callable[[str, bool], None] | None = None) -> None:
        """Call ``on_status`` for every published status and ``on_alive(name, alive)`` for every token
        change (the current tokens first), from Zenoh's threads, until ``close()``."""
        self._subscriptions.append(self.session.declare_subscriber(
            status_key(self.cell_id), lambda s: on_status(json.loads(s.payload.to_bytes()))))
        if on_alive is not None:
            prefix = alive_key(self.cell_id, "")
            self._subscriptions.append(self.session.liveliness().declare_subscriber(
                alive_key(self.cell_id), lambda s: on_alive(str(s.key_expr)[len(prefix):],
                                                            s.kind == zenoh.SampleKind.PUT), history=True))

    def close(self) -> None:
        for sub in self._subscriptions:
            sub.undeclare()
        self._subscriptions.clear()
        self.session.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class StatusFollower:
    """Orders what a follower sees: drops repeats (the late-join answer and the first publications
    overlap), reports gaps in ``seq`` and a restarted supervisor (a new ``run``)."""

    def __init__(self):
        self.run: str | None = None
        self.last_seq = 0
        self.missed = 0

    def accept(self, status: dict) -> tuple[bool, str]:
        """(show it?, a note for the operator or '')."""
        seq, run = int(status.get("seq", 0)), status.get("run")
        if run != self.run:
            note = f"supervisor run {run}" if self.run is None else f"a new run: {run} (was {self.run})"
            self.run, self.last_seq = run, seq
            return True, note
        if seq <= self.last_seq:
            return False, ""
        gap = seq - self.last_seq - 1
        self.last_seq = seq
        if gap:
            self.missed += gap
            return True, f"missed {gap} status message(s) before seq {seq}"
        return True, ""
