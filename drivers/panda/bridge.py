"""The Panda bridge process core: Zenoh on one side, a robot backend on the other.

It publishes the backend's state at ``state_rate_hz``, serves the command
queryables (each request runs in its own thread, so a stop is never queued behind a
move), follows servo setpoints, declares its liveliness token and watches the
supervisors' tokens: when a supervisor session vanishes mid-motion the arm is braked
to rest (dead-man). Keys and payloads: ``drivers/panda/keys.py``.

Its own envelope (``bridge_limits.py``) checks every servo setpoint and motion command
against the config's limits; a refused setpoint is answered on ``servo/refused``, a
refused command with a ``safety`` error reply. Who may reach it (loopback by default;
beyond loopback only mutual TLS with an ACL for the supervisor's certificate) is
``bridge_security.py``'s, checked before anything starts.
"""

import dataclasses
import json
import logging
import threading
import time
from dataclasses import dataclass

import zenoh

from core.errors import DeviceError, PlanningError, SafetyStop
from drivers.panda.backend import PandaBackend, Unsupported
from drivers.panda.bridge_commands import CommandFailed, PandaCommands
from drivers.panda.bridge_limits import BridgeEnvelope
from drivers.panda.bridge_security import access_control, check_listen_policy
from drivers.panda.keys import (CAPTURE_ENCODING, COMMAND_ENCODING, COMMANDS, STATE_ENCODING, command_key, key)
from drivers.panda.messages import BadRequest, decode_servo, encode_state, error_reply, ok_reply, parse_request
from drivers.panda.motion import Busy
from drivers.zenoh_config import TlsFiles, peer_config
from planning.kinematics import RobotModel

log = logging.getLogger("panda_bridge")

# The state loop keeps its grid through stalls up to this long (s), publishing the periods it
# missed back to back, so the rate holds on a loaded host; a longer stall starts a new grid
# rather than a burst of stale-timed states.
CATCH_UP_S = 0.05


@dataclass(frozen=True)
class BridgeOptions:
    """Where and how the bridge serves. ``max_seconds``: exit after this long (tests)."""

    endpoint: str
    key_prefix: str = "cell/panda"
    state_rate_hz: float = 200.0
    max_tcp_speed_m_s: float = 0.5
    lease_s: float = 1.0
    tls: TlsFiles | None = None
    max_seconds: float | None = None
    supervisor_cn: str = "supervisor"  # the only certificate name the ACL lets command the bridge
    envelope: BridgeEnvelope | None = None  # None only for tests of the bare core


class PandaBridge:
    """Serve one backend over Zenoh until ``run``'s stop event is set (or max_seconds)."""

    def __init__(self, backend: PandaBackend, model: RobotModel, options: BridgeOptions):
        self.backend, self.options = backend, options
        # Refuse a forbidden listen address before anything starts (ConfigError says how to fix it).
        self.acl = check_listen_policy(options.endpoint, options.tls, options.supervisor_cn)
        self.envelope = options.envelope
        self.commands = PandaCommands(backend, model, max_tcp_speed_m_s=options.max_tcp_speed_m_s,
                                      envelope=options.envelope)
        self._seq = 0
        self._latest: bytes | None = None
        self._publisher: zenoh.Publisher | None = None
        self._publish_lock = threading.Lock()
        self._declared = []
        self.counters = {"published": 0, "servo": 0, "servo_refused": 0, "commands": 0, "dead_man_stops": 0}
        self._refusals: zenoh.Publisher | None = None
        self._queries: set[threading.Thread] = set()
        self._queries_lock = threading.Lock()
        self._closing = False

    def run(self, stop: threading.Event) -> None:
        """Start the backend, serve, and shut down cleanly when ``stop`` is set."""
        self.backend.start()
        try:
            config = peer_config(listen=[self.options.endpoint], lease_s=self.options.lease_s, tls=self.options.tls)
            if self.acl:
                config.insert_json5("access_control", access_control(self.options.key_prefix, self.options.supervisor_cn))
            session = zenoh.open(config)
        except zenoh.ZError as exc:
            self.backend.close()
            raise DeviceError(f"the Panda bridge cannot listen on {self.options.endpoint}: {exc}; is another "
                              "bridge running there, or is the endpoint (or its TLS files) wrong?") from exc
        try:
            self._declare(session)
            log.info("panda bridge (%s) serving %s on %s", self.backend.name, self.options.key_prefix,
                     self.options.endpoint)
            self._publish_until(stop)
        finally:
            self._shutdown(session)

    # -- declarations -----------------------------------------------------------------
    def _declare(self, s: zenoh.Session) -> None:
        p = self.options.key_prefix
        self._publisher = s.declare_publisher(key(p, "state"), encoding=zenoh.Encoding(STATE_ENCODING),
                                              congestion_control=zenoh.CongestionControl.DROP,
                                              priority=zenoh.Priority.REAL_TIME, express=True)
        self._refusals = s.declare_publisher(key(p, "servo/refused"), encoding=zenoh.Encoding(COMMAND_ENCODING))
        self._declared += [
            # Direct (not via a Python hand-off thread): the state reply is the round-trip benchmark.
            s.declare_queryable(key(p, "state"), zenoh.handlers.Callback(self._on_state_query, indirect=False)),
            s.declare_subscriber(key(p, "servo"), self._on_servo),
            s.liveliness().declare_subscriber(key(p, "supervisor/*"), self._on_supervisor),
            s.declare_queryable(key(p, "camera/capture"), self._threaded(self._serve_capture)),
            s.declare_queryable(key(p, "sim/fault"), self._threaded(self._serve_fault)),
        ]
        for command in COMMANDS:
            self._declared.append(s.declare_queryable(command_key(p, command),
                                                      self._threaded(self._serve_command, command)))
        self._publish_once()  # the first state exists before anyone can see the token
        # Declared last: a supervisor that sees the token finds every queryable in place.
        self._token = s.liveliness().declare_token(key(p, "alive"))

    # -- state ----------------------------------------------------------------------------
    def _publish_until(self, stop: threading.Event) -> None:
        period = 1.0 / self.options.state_rate_hz
        end = None if self.options.max_seconds is None else time.monotonic() + self.options.max_seconds
        next_t = time.monotonic()
        while not stop.is_set():
            if end is not None and time.monotonic() > end:
                log.warning("panda bridge: --max-seconds %.1f reached; exiting", self.options.max_seconds)
                return
            self._publish_once()
            next_t += period
            delay = next_t - time.monotonic()
            if delay < -CATCH_UP_S:  # a long stall: restart the grid rather than burst
                next_t, delay = time.monotonic(), 0.0
            stop.wait(max(0.0, delay))

    def _publish_once(self) -> int:
        """Publish the backend's newest state (the loop, and commands before they reply); its seq."""
        with self._publish_lock:
            self._seq += 1
            payload = encode_state(dataclasses.replace(self.backend.state(), seq=self._seq))
            self._latest = payload
            if self._publisher is not None:
                self._publisher.put(payload)
                self.counters["published"] += 1
            return self._seq

    def _on_state_query(self, query: zenoh.Query) -> None:
        with query:
            query.reply(query.key_expr, self._latest, encoding=zenoh.Encoding(STATE_ENCODING))

    # -- servo and dead-man -------------------------------------------------------------
    def _on_servo(self, sample: zenoh.Sample) -> None:
        seq = None
        try:
            seq, q = decode_servo(sample.payload.to_bytes())
            reason = self.backend.motion_blocker()
            if reason:
                raise SafetyStop(reason)
            if self.envelope is not None:
                q = self.envelope.check_servo(q, self.backend.motion.setpoint()[0])
            self.backend.motion.servo(q)
            self.counters["servo"] += 1
        except (ValueError, SafetyStop, PlanningError, Busy) as exc:
            self._answer_refusal(seq, exc)
            self.counters["servo_refused"] += 1
            if self.counters["servo_refused"] % 100 == 1:  # rate-limited: a stream refuses in bursts
                log.warning("servo setpoint refused (%d so far): %s", self.counters["servo_refused"], exc)
            if isinstance(exc, (SafetyStop, PlanningError)) and self.backend.motion.phase == "servo":
                self.backend.motion.stop("stopped", f"servo setpoint refused: {exc}")

    def _answer_refusal(self, seq: int | None, exc: Exception) -> None:
        """Tell the supervisor which setpoint was refused and why (``servo/refused``)."""
        kind = "safety" if isinstance(exc, (SafetyStop, PlanningError)) else "busy" if isinstance(exc, Busy) \
            else "bad_request"
        body = {"seq": seq, "kind": kind, "message": str(exc), "quantity": getattr(exc, "quantity", None),
                "value": getattr(exc, "value", None), "limit": getattr(exc, "limit", None)}
        if self._refusals is not None:
            self._refusals.put(json.dumps(body, default=str))

    def _on_supervisor(self, sample: zenoh.Sample) -> None:
        if sample.kind == zenoh.SampleKind.DELETE and self.backend.motion.phase in ("moving", "servo"):
            self.counters["dead_man_stops"] += 1
            log.warning("supervisor %s vanished mid-motion: braking to rest", sample.key_expr)
            self.backend.motion.stop("stopped", f"the supervisor session {sample.key_expr} vanished")

    # -- queries that block ---------------------------------------------------------------
    def _threaded(self, serve, *args):
        """A queryable callback that hands the query to a thread of its own.

        The threads are counted so that shutdown can wait for them: a thread still replying through
        zenoh when the interpreter exits is unwound inside Rust code, and the process aborts
        ("FATAL: exception not rethrown", exit -6) instead of exiting cleanly.
        """
        def run(query: zenoh.Query) -> None:
            try:
                serve(*args, query)
            finally:
                with self._queries_lock:
                    self._queries.discard(threading.current_thread())

        def callback(query: zenoh.Query) -> None:
            with self._queries_lock:
                if self._closing:
                    with query:
                        _reply_error(query, "stopped", "the bridge is shutting down")
                    return
                thread = threading.Thread(target=run, args=(query,), daemon=True, name="panda-query")
                self._queries.add(thread)
                thread.start()
        return callback

    def _join_queries(self, timeout_s: float) -> None:
        """Refuse new queries and wait (bounded) for those in flight to reply."""
        with self._queries_lock:
            self._closing = True
            running = list(self._queries)
        deadline = time.monotonic() + timeout_s
        for thread in running:
            thread.join(max(0.0, deadline - time.monotonic()))
        left = [t for t in running if t.is_alive()]
        if left:
            log.warning("%d bridge queries still running at shutdown", len(left))

    def _serve_command(self, command: str, query: zenoh.Query) -> None:
        with query:
            self.counters["commands"] += 1
            try:
                request = parse_request(command, _payload(query))
                fields = self.commands.run(command, request)
                # Publish the command's outcome before replying: the reply names that state.
                fields["state_seq"] = self._publish_once()
                query.reply(query.key_expr, ok_reply(**fields), encoding=zenoh.Encoding(COMMAND_ENCODING))
            except BadRequest as exc:
                _reply_error(query, "bad_request", str(exc))
            except CommandFailed as exc:
                log.info("%s refused/failed (%s): %s", command, exc.kind, exc)
                _reply_error(query, exc.kind, str(exc))
            except Exception as exc:  # a bug must still answer the supervisor, not leave it waiting
                log.exception("%s crashed", command)
                _reply_error(query, "fault", f"{command} failed inside the bridge: {exc!r}")

    def _serve_capture(self, query: zenoh.Query) -> None:
        with query:
            try:
                query.reply(query.key_expr, self.backend.capture(timeout_s=30.0),
                            encoding=zenoh.Encoding(CAPTURE_ENCODING))
            except Unsupported as exc:
                _reply_error(query, "unsupported", str(exc))
            except Exception as exc:
                log.exception("capture failed")
                _reply_error(query, "fault", f"camera capture failed: {exc!r}")

    def _serve_fault(self, query: zenoh.Query) -> None:
        with query:
            try:
                fault = json.loads(_payload(query) or b"{}").get("fault", "")
                query.reply(query.key_expr, ok_reply(**self.backend.inject_fault(fault)),
                            encoding=zenoh.Encoding(COMMAND_ENCODING))
            except Unsupported as exc:
                _reply_error(query, "unsupported", str(exc))
            except (ValueError, KeyError) as exc:
                _reply_error(query, "bad_request", str(exc))

    # -- shutdown --------------------------------------------------------------------------
    def _shutdown(self, session: zenoh.Session) -> None:
        # Brake first, while the supervisor can still watch the state; then vanish.
        try:
            self.backend.motion.stop("stopped", "the bridge is shutting down").wait(2.0)
        finally:
            self._join_queries(timeout_s=3.0)  # the braked move answers "stopped" first
            session.close()
            self.backend.close()
            log.info("panda bridge stopped: %s", self.counters)


def _payload(query: zenoh.Query) -> bytes | None:
    return query.payload.to_bytes() if query.payload is not None else None


def _reply_error(query: zenoh.Query, kind: str, message: str) -> None:
    query.reply_err(error_reply(kind, message), encoding=zenoh.Encoding(COMMAND_ENCODING))
