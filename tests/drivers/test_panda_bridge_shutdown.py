"""The bridge's shutdown waits for the queries in flight before its Zenoh session closes.

A query thread still inside zenoh when the interpreter exits is unwound through Rust code and the
bridge process aborts ("FATAL: exception not rethrown", exit -6): CI saw it once on SIGTERM during
a move. These tests drive the bridge's own callback and shutdown with stand-ins for the backend,
the session and the query (no process, no network), so that the ordering is checked every time.
"""

from __future__ import annotations

import threading
import time

from drivers.panda.bridge import BridgeOptions, PandaBridge


class _Motion:
    def __init__(self):
        self.stopped = threading.Event()

    def stop(self, name, reason):
        self.stopped.set()
        return self.stopped


class _Backend:
    name = "stand-in"

    def __init__(self):
        self.motion = _Motion()
        self.closed = False

    def close(self):
        self.closed = True


class _Session:
    def __init__(self, replies):
        self.replies = replies
        self.replies_at_close = None

    def close(self):
        self.replies_at_close = list(self.replies)


class _Query:
    key_expr = "test/panda/cmd"

    def __init__(self, replies):
        self.replies = replies

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def reply_err(self, payload, encoding=None):
        self.replies.append(("err", bytes(payload) if isinstance(payload, (bytes, bytearray)) else payload))


def _bridge():
    return PandaBridge(_Backend(), model=None, options=BridgeOptions(endpoint="tcp/127.0.0.1:7447"))


def test_shutdown_waits_for_a_query_that_answers_after_the_brake():
    bridge = _bridge()
    replies: list = []

    def serve_move(query):
        # Like move_joints: blocked until the brake, then it still has to reply.
        bridge.backend.motion.stopped.wait(5.0)
        time.sleep(0.05)  # the reply's own work (encoding, zenoh), not synchronisation
        replies.append(("move", "stopped"))

    bridge._threaded(serve_move)(_Query(replies))
    session = _Session(replies)
    bridge._shutdown(session)
    assert session.replies_at_close == [("move", "stopped")], "the session closed under a reply"
    assert bridge.backend.closed


def test_a_query_that_arrives_during_shutdown_is_refused_not_started():
    bridge = _bridge()
    bridge._shutdown(_Session([]))
    replies: list = []
    started = []
    bridge._threaded(lambda query: started.append(query))(_Query(replies))
    assert not started
    assert len(replies) == 1 and replies[0][0] == "err" and b"shutting down" in replies[0][1]
