"""Shared by the Panda bridge tests: a sim bridge process and a connected client."""

import contextlib
import threading
import time

from drivers.panda import PandaZenoh
from sim_fakes.panda import SimBridgeProcess

# Generous: a bridge process imports pinocchio and opens Zenoh in ~1.5 s, slower on a busy machine.
CONNECT_TIMEOUT_S = 30.0


def client_for(sim_config, bridge: SimBridgeProcess, **over) -> PandaZenoh:
    cfg = sim_config.panda.model_copy(update={"connect_timeout_s": CONNECT_TIMEOUT_S, **over})
    return PandaZenoh(cfg, endpoint=bridge.endpoint, key_prefix=bridge.key_prefix)


@contextlib.contextmanager
def bridge_and_client(sim_config, tmp_path, *, max_seconds: float = 50.0, extra_args=()):
    """A sim bridge process (ended on exit, and by itself after ``max_seconds``) and a client."""
    bridge = SimBridgeProcess(max_seconds=max_seconds, log_path=tmp_path / "bridge.log", extra_args=extra_args)
    with bridge:
        client = client_for(sim_config, bridge)
        client.connect()
        try:
            yield bridge, client
        finally:
            client.close()


class InThread:
    """Run a blocking call in a thread; ``result()`` joins it and re-raises its exception."""

    def __init__(self, fn, *args, **kwargs):
        self._out: dict = {}
        self.started = time.monotonic()
        self.thread = threading.Thread(target=self._run, args=(fn, args, kwargs), daemon=True)
        self.thread.start()

    def _run(self, fn, args, kwargs):
        try:
            self._out["value"] = fn(*args, **kwargs)
        except BaseException as exc:  # handed to result()
            self._out["error"] = exc
        self._out["ended"] = time.monotonic()

    def result(self, timeout_s: float):
        self.thread.join(timeout_s)
        if self.thread.is_alive():
            raise AssertionError(f"the call did not end within {timeout_s} s")
        if "error" in self._out:
            raise self._out["error"]
        return self._out["value"]

    @property
    def ended_at(self) -> float:
        return self._out["ended"]
