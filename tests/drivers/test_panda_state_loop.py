"""The bridge's state loop holds its rate through the short stalls of a loaded host.

The loop is driven with a stand-in backend (no process, no network) whose state read stalls
12 ms (over two 5 ms periods) on every tenth call, as a busy 2-core CI machine does; CI saw the
bridge stream at 176 Hz of 200 when each such stall restarted the loop's grid.
"""

from __future__ import annotations

import dataclasses
import threading
import time

import pytest

from drivers.panda import bridge as bridge_module
from drivers.panda.bridge import BridgeOptions, PandaBridge


@dataclasses.dataclass(frozen=True)
class _State:
    seq: int = 0


class _StallingBackend:
    name = "stand-in"

    def __init__(self, every: int, stall_s: float):
        self.every, self.stall_s, self.reads = every, stall_s, 0

    def state(self):
        self.reads += 1
        if self.reads % self.every == 0:
            time.sleep(self.stall_s)  # the stall being simulated, not synchronisation
        return _State()


def test_the_state_rate_holds_through_stalls_shorter_than_the_catch_up(monkeypatch):
    monkeypatch.setattr(bridge_module, "encode_state", lambda state: b"")
    assert 0.012 < bridge_module.CATCH_UP_S
    seconds, rate_hz = 1.0, 200.0
    bridge = PandaBridge(_StallingBackend(every=10, stall_s=0.012), model=None,
                         options=BridgeOptions(endpoint="tcp/127.0.0.1:7447", state_rate_hz=rate_hz,
                                               max_seconds=seconds))
    start = time.monotonic()
    bridge._publish_until(threading.Event())  # returns by itself after max_seconds
    elapsed = time.monotonic() - start
    assert bridge._seq / elapsed == pytest.approx(rate_hz, rel=0.05)
