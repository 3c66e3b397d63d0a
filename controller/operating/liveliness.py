"""Liveliness of the supervisor and of every device it drives, as Zenoh liveliness tokens.

``cell/<id>/alive/supervisor`` lives as long as the operating session; ``cell/<id>/alive/device/<n>``
while device ``n`` reports healthy. A token vanishes when the device turns unhealthy, when the
supervisor closes it, and (through the link lease) when the supervisor's process dies or its host
drops off the network, so a station sees a dead cell without any message from it.
"""

import threading
from typing import Callable

import zenoh

from controller.operating.keys import alive_key, device_alive_key


def health_dict(health) -> dict[str, dict]:
    """``devices.health()`` as JSON: ``{name: {ok, state, detail}}``."""
    return {name: {"ok": bool(h.ok), "state": h.state, "detail": h.detail} for name, h in sorted(health.items())}


class HealthWatch:
    """Samples ``devices.health()`` every ``period_s`` in its own thread, keeps one token per healthy
    device and hands every sample to ``on_sample``. ``close()`` stops the thread and drops the tokens."""

    def __init__(self, session: zenoh.Session, cell_id: str, devices, on_sample: Callable[[dict], None],
                 *, period_s: float = 0.25):
        self.session, self.cell_id, self.devices = session, cell_id, devices
        self.on_sample, self.period_s = on_sample, period_s
        self.tokens: dict[str, object] = {}
        self._supervisor = session.liveliness().declare_token(alive_key(cell_id, "supervisor"))
        self._stop = threading.Event()
        self.sample()  # the first status already carries the health
        self._thread = threading.Thread(target=self._loop, name="operating-health", daemon=True)
        self._thread.start()

    def sample(self) -> dict[str, dict]:
        try:
            health = health_dict(self.devices.health())
        except Exception as exc:  # noqa: BLE001 - a failing health call is itself the news
            health = {"devices": {"ok": False, "state": "error", "detail": f"{type(exc).__name__}: {exc}"}}
        self.on_sample(health)  # first: a watcher that sees a token go finds the status saying why
        for name, h in health.items():
            if h["ok"] and name not in self.tokens:
                self.tokens[name] = self.session.liveliness().declare_token(device_alive_key(self.cell_id, name))
            elif not h["ok"] and name in self.tokens:
                self.tokens.pop(name).undeclare()
        for name in [n for n in self.tokens if n not in health]:
            self.tokens.pop(name).undeclare()
        return health

    def _loop(self) -> None:
        while not self._stop.wait(self.period_s):
            self.sample()

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)
        for token in self.tokens.values():
            token.undeclare()
        self.tokens.clear()
        self._supervisor.undeclare()
