"""The supervisor's Panda: an ``Arm`` that talks to the Panda bridge over Zenoh.

- State arrives on ``<prefix>/state`` at the bridge's rate (>= 100 Hz) and is kept as
  the newest sample; every read checks that the bridge is alive and the sample fresh.
- Commands are Zenoh queries to ``<prefix>/cmd/*``; each waits for its reply with a
  deadline while watching the bridge's liveliness token, so a bridge that dies
  mid-command ends the call with ``DeviceError`` within milliseconds (a killed process
  closes its socket) and at worst within the link lease (a silent link).
- The bridge's token is watched with ``history=True``: a bridge that was already
  running is seen at once. The client declares ``<prefix>/supervisor/<zid>``, so the
  bridge brakes the arm if this session vanishes mid-motion.
Poses: flange in the Panda base frame (panda_link0), 4x4 (m). Joint values (rad).
"""

import json
import threading
import time

import numpy as np
import zenoh

from config.schema import PandaConfig
from core.errors import DeviceError, DeviceTimeout, LimitViolation, SafetyStop
from drivers.interfaces import (Arm, GripperStatus, Health, JointState, ObjectDetection, RGBDFrame, SafetyState,
                                ToolPose)
from drivers.panda.keys import COMMAND_ENCODING, ERROR_KINDS, SERVO_ENCODING, command_key, key, supervisor_key
from drivers.panda.messages import PandaState, decode_capture, decode_state, encode_request, encode_servo
from drivers.zenoh_config import TlsFiles, peer_config

# Beyond a command's own timeout, how long to wait for its reply (s): the bridge's loop
# grace (1 s) plus transport.
REPLY_MARGIN_S = 2.0
STOP_WAIT_S = 3.0
SETTLE_WAIT_S = 1.0  # for the state published with a reply
_EXCEPTIONS = {"SafetyStop": SafetyStop, "DeviceTimeout": DeviceTimeout, "DeviceError": DeviceError}


class PandaZenoh(Arm):
    """The Panda through its bridge at ``endpoint`` (default ``config.bridge_endpoint``)."""

    n_dof = 7

    def __init__(self, config: PandaConfig, *, name: str = "panda", endpoint: str | None = None,
                 key_prefix: str | None = None, connect_timeout_s: float | None = None):
        super().__init__(name)
        self.config = config
        self.endpoint = endpoint or config.bridge_endpoint
        self.prefix = key_prefix or config.key_prefix
        self.connect_timeout_s = connect_timeout_s or config.connect_timeout_s
        self._cond = threading.Condition()
        self._session: zenoh.Session | None = None
        self._entities: list = []
        self._reset_link_state()

    def _reset_link_state(self) -> None:
        self._latest: PandaState | None = None
        self._latest_rx_ns = 0
        self._alive = False
        self._vanished_ns: int | None = None
        self._servo_seq = 0
        self._refusal: dict | None = None  # the bridge's answer to a refused servo setpoint, not yet raised
        self._counters = {"states": 0, "seq_gaps": 0, "bad_states": 0, "bridge_appeared": 0, "bridge_vanished": 0,
                          "servo_refused": 0}

    # -- connection -------------------------------------------------------------------
    def _connect(self) -> None:
        self._reset_link_state()
        c = self.config
        tls = TlsFiles(c.tls_root_ca, c.tls_certificate, c.tls_private_key)
        try:
            self._session = s = zenoh.open(peer_config(connect=[self.endpoint], lease_s=c.link_lease_s, tls=tls))
        except zenoh.ZError as exc:
            raise DeviceError(f"{self.name}: cannot open a Zenoh session towards {self.endpoint}: {exc}; check the "
                              "endpoint syntax (tcp/HOST:PORT or tls/HOST:PORT) and the TLS files") from exc
        self._entities = [
            s.declare_subscriber(key(self.prefix, "state"), self._on_state),
            s.declare_subscriber(key(self.prefix, "servo/refused"), self._on_servo_refused),
            s.liveliness().declare_subscriber(key(self.prefix, "alive"), self._on_alive, history=True),
            s.liveliness().declare_token(supervisor_key(self.prefix, str(s.zid()))),
        ]
        self._servo_pub = s.declare_publisher(key(self.prefix, "servo"), encoding=zenoh.Encoding(SERVO_ENCODING),
                                              congestion_control=zenoh.CongestionControl.DROP,
                                              priority=zenoh.Priority.REAL_TIME, express=True)
        with self._cond:
            ready = self._cond.wait_for(lambda: self._alive and self._latest is not None, self.connect_timeout_s)
        if not ready:
            self._close()
            raise DeviceTimeout(f"{self.name}: no Panda bridge answered on {self.endpoint} (key prefix {self.prefix}) "
                                f"within {self.connect_timeout_s} s; start it with `cell bridge panda --backend "
                                f"libfranka|sim --endpoint {self.endpoint}` and check the endpoint")

    def _close(self) -> None:
        session, self._session = self._session, None
        self._entities = []
        if session is not None:
            session.close()
        with self._cond:
            self._alive = False
            self._cond.notify_all()

    def _health(self) -> Health:
        age_ms = (time.monotonic_ns() - self._latest_rx_ns) / 1e6 if self._latest_rx_ns else float("inf")
        ok = self._alive and age_ms <= self.config.state_timeout_s * 1e3
        state = self.safety_state().value
        detail = f"bridge {'alive' if self._alive else 'gone'} on {self.endpoint}, newest state {age_ms:.1f} ms old"
        return Health(ok=ok and state in ("normal", "reduced"), state=state, detail=detail,
                      counters=dict(self._counters))

    # -- zenoh callbacks (zenoh's threads) ------------------------------------------------
    def _on_state(self, sample: zenoh.Sample) -> None:
        try:
            state = decode_state(sample.payload.to_bytes())
        except ValueError:
            self._counters["bad_states"] += 1
            return
        with self._cond:
            if self._latest is not None and state.seq > self._latest.seq + 1:
                self._counters["seq_gaps"] += 1
            self._latest, self._latest_rx_ns = state, time.monotonic_ns()
            self._counters["states"] += 1
            self._cond.notify_all()

    def _on_servo_refused(self, sample: zenoh.Sample) -> None:
        try:
            refusal = json.loads(sample.payload.to_bytes())
        except ValueError:
            return
        with self._cond:
            self._refusal = refusal
            self._counters["servo_refused"] += 1
            self._cond.notify_all()

    def wait_for_servo_refusal(self, timeout_s: float) -> dict | None:
        """The bridge's newest answer to a refused setpoint (and clear it), or None within ``timeout_s``."""
        with self._cond:
            self._cond.wait_for(lambda: self._refusal is not None, timeout_s)
            refusal, self._refusal = self._refusal, None
            return refusal

    def _on_alive(self, sample: zenoh.Sample) -> None:
        with self._cond:
            self._alive = sample.kind == zenoh.SampleKind.PUT
            if self._alive:  # a (re)started bridge: nothing from an earlier one counts
                self._counters["bridge_appeared"] += 1
                self._vanished_ns, self._latest, self._latest_rx_ns = None, None, 0
            else:
                self._counters["bridge_vanished"] += 1
                self._vanished_ns = time.monotonic_ns()
            self._cond.notify_all()

    # -- state ----------------------------------------------------------------------------
    @property
    def bridge_alive(self) -> bool:
        return self.connected and self._alive

    def state(self) -> PandaState:
        """The newest state; DeviceError when the bridge is gone or its state is stale."""
        self._require_link()
        return self._latest

    def wait_for_state(self, predicate, timeout_s: float) -> PandaState:
        """Block until a fresh state satisfies ``predicate``.

        DeviceError at once when the bridge has vanished; a missing or stale stream is
        waited out until ``timeout_s`` (then DeviceError naming it); DeviceTimeout when
        states arrive but none matches.
        """
        self.require_connected()
        deadline = time.monotonic() + timeout_s
        with self._cond:
            while True:
                problem = self._link_problem()
                if problem is None and predicate(self._latest):
                    return self._latest
                if not self._alive and self._vanished_ns is not None:
                    raise DeviceError(f"{self.name}: {problem}")
                left = deadline - time.monotonic()
                if left <= 0:
                    if problem:
                        raise DeviceError(f"{self.name}: {problem}")
                    s = self._latest
                    raise DeviceTimeout(f"{self.name}: no state matched within {timeout_s} s; newest: "
                                        f"q={np.round(s.q, 4).tolist()} motion={s.motion_name} mode={s.mode_name}")
                self._cond.wait(min(left, self.config.state_timeout_s))

    def joint_state(self) -> JointState:
        s = self.state()
        return JointState(s.t_ns, s.q.copy(), s.dq.copy())

    def tool_pose(self) -> ToolPose:
        s = self.state()
        return ToolPose(s.t_ns, s.T_base_flange.copy())

    def external_wrench(self) -> np.ndarray:
        """Estimated external wrench at the end effector, base frame: [fx fy fz (N), mx my mz (Nm)]."""
        return self.state().wrench_ext.copy()

    def safety_state(self) -> SafetyState:
        if not self.connected or self._link_problem() is not None:
            return SafetyState.DISCONNECTED
        return self._latest.safety_state

    def _link_problem(self) -> str | None:
        if not self._alive:
            if self._vanished_ns is None:
                return f"the Panda bridge on {self.endpoint} has not appeared"
            ago = (time.monotonic_ns() - self._vanished_ns) / 1e9
            return (f"the Panda bridge on {self.endpoint} vanished {ago:.2f} s ago (liveliness token gone); the arm's "
                    "own controller stops it when the bridge's control loop ends. Restart the bridge, check the arm")
        if self._latest is None:
            return f"the Panda bridge on {self.endpoint} has sent no state yet"
        age = (time.monotonic_ns() - self._latest_rx_ns) / 1e9
        if age > self.config.state_timeout_s:
            return (f"the Panda bridge on {self.endpoint} sent no state for {age:.2f} s (limit "
                    f"{self.config.state_timeout_s} s): it is stalled or the link is failing")
        return None

    def _require_link(self) -> None:
        self.require_connected()
        problem = self._link_problem()
        if problem:
            raise DeviceError(f"{self.name}: {problem}")

    # -- commands ---------------------------------------------------------------------------
    def move_joints(self, q, *, speed_scale: float = 0.5, timeout_s: float = 30.0) -> JointState:
        q = _joint_vector(self.name, q)
        return self._settled(self._call("move_joints", timeout_s + REPLY_MARGIN_S, q=q, speed_scale=speed_scale,
                                        timeout_s=timeout_s))

    def move_pose(self, T_base_tool, *, linear: bool = False, speed_scale: float = 0.5,
                  timeout_s: float = 30.0) -> JointState:
        T = np.asarray(T_base_tool, float)
        if T.shape != (4, 4) or not np.all(np.isfinite(T)):
            raise SafetyStop(f"{self.name}: move_pose needs a finite 4x4 flange pose, got shape {T.shape}")
        return self._settled(self._call("move_pose", timeout_s + REPLY_MARGIN_S, T_base_flange=T,
                                        linear=bool(linear), speed_scale=speed_scale, timeout_s=timeout_s))

    def servo_joints(self, q) -> None:
        """Publish one setpoint; a setpoint the bridge refused since the last call raises LimitViolation
        (or SafetyStop) here, with the bridge's reason."""
        q = _joint_vector(self.name, q)
        self._require_link()
        with self._cond:
            refusal, self._refusal = self._refusal, None
        if refusal is not None:
            raise LimitViolation(f"{self.name}: the bridge refused servo setpoint {refusal.get('seq')} "
                                 f"({refusal.get('kind')}): {refusal.get('message')}",
                                 quantity=refusal.get("quantity") or refusal.get("kind"),
                                 value=refusal.get("value"), limit=refusal.get("limit"))
        self._servo_seq += 1
        self._servo_pub.put(encode_servo(self._servo_seq, q))

    def stop(self) -> None:
        """Brake to rest; returns once the state stream shows the arm at rest."""
        self._settled(self._call("stop", STOP_WAIT_S))

    def _settled(self, reply: dict) -> JointState:
        """The joint state the bridge published with its reply (``state_seq``): the stream
        and the reply travel separately, so the newest sample may still predate it."""
        s = self.wait_for_state(lambda s: s.seq >= reply.get("state_seq", 0), SETTLE_WAIT_S)
        return JointState(s.t_ns, s.q.copy(), s.dq.copy())

    def recover(self, *, timeout_s: float = 10.0) -> SafetyState:
        """Clear a reflex (automatic error recovery); the new safety state."""
        seq = self._call("recover", timeout_s).get("state_seq", 0)
        return self.wait_for_state(lambda s: s.seq >= seq, SETTLE_WAIT_S).safety_state

    def gripper(self, action: str, *, width_m: float = 0.08, speed_m_s: float = 0.05, force_n: float = 20.0,
                epsilon_m: float = 0.005, timeout_s: float = 10.0) -> GripperStatus:
        """Franka Hand: ``home``, ``move`` (to width_m), ``grasp`` (width_m, force_n) or ``stop``."""
        reply = self._call("gripper", timeout_s + REPLY_MARGIN_S, action=action, width_m=width_m,
                           speed_m_s=speed_m_s, force_n=force_n, epsilon_m=epsilon_m, timeout_s=timeout_s)
        detection = ObjectDetection.CONTACT_CLOSING if reply["grasped"] else ObjectDetection.AT_POSITION
        return GripperStatus(time.monotonic_ns(), True, float(reply["width_m"]), detection)

    def capture(self, *, timeout_s: float = 30.0) -> tuple[RGBDFrame, np.ndarray]:
        """One RGB-D frame from the bridge's camera and the flange pose T_base_flange at capture."""
        reply = self._query(key(self.prefix, "camera/capture"), "capture", timeout_s, b"{}")
        header, colour, depth = decode_capture(reply)
        frame = RGBDFrame(header["t_ns"], colour, depth, header["depth_scale"])
        return frame, np.array(header["T_base_flange"]).reshape(4, 4)

    def inject_fault(self, fault: str, *, timeout_s: float = 5.0) -> dict:
        """Sim bridge only: ``reflex``, ``user_stop`` or ``release_user_stop``."""
        payload = json.dumps({"fault": fault}).encode()
        return json.loads(self._query(key(self.prefix, "sim/fault"), "sim/fault", timeout_s, payload))

    # -- request / reply --------------------------------------------------------------------
    def _call(self, command: str, wait_s: float, **fields) -> dict:
        payload = encode_request(command, **fields)
        return json.loads(self._query(command_key(self.prefix, command), command, wait_s, payload))

    def _query(self, selector: str, what: str, wait_s: float, payload: bytes) -> bytes:
        """Send one query and wait for its reply while watching the bridge's liveliness."""
        self._require_link()
        box: dict = {}

        def on_reply(reply: zenoh.Reply) -> None:
            with self._cond:
                ok = reply.ok is not None
                box.setdefault("reply", (ok, (reply.ok if ok else reply.err).payload.to_bytes()))
                self._cond.notify_all()

        def on_final() -> None:
            with self._cond:
                box["final"] = True
                self._cond.notify_all()

        t0 = time.monotonic()
        self._session.get(selector, zenoh.handlers.Callback(on_reply, on_final), payload=payload,
                          encoding=zenoh.Encoding(COMMAND_ENCODING), timeout=wait_s)
        with self._cond:
            self._cond.wait_for(lambda: "reply" in box or "final" in box or not self._alive, wait_s)
            if "reply" not in box and "final" in box:
                # Ended without a reply: when the bridge died, its token's DELETE is a few ms behind.
                self._cond.wait_for(lambda: not self._alive, self.config.state_timeout_s)
        took = time.monotonic() - t0
        if "reply" not in box:
            if not self._alive:
                raise DeviceError(f"{self.name}: {what} was cut off after {took:.2f} s: {self._link_problem()}")
            if "final" in box:
                raise DeviceError(f"{self.name}: {what} ended after {took:.2f} s without a reply from the bridge on "
                                  f"{self.endpoint}; check its log")
            raise DeviceTimeout(f"{self.name}: {what} got no reply from the bridge within {wait_s:.1f} s")
        ok, payload = box["reply"]
        if ok:
            return payload
        try:
            error = json.loads(payload)
        except ValueError:  # not the bridge's JSON: Zenoh's own error (its query timeout)
            raise DeviceTimeout(f"{self.name}: {what} failed in Zenoh after {took:.2f} s: {payload[:200]!r}") from None
        exc = _EXCEPTIONS.get(ERROR_KINDS.get(error.get("kind"), "DeviceError"), DeviceError)
        raise exc(f"{self.name}: {what} refused by the bridge ({error.get('kind')}): {error.get('message')}")


def _joint_vector(name: str, q) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.shape != (7,) or not np.all(np.isfinite(q)):
        raise SafetyStop(f"{name}: a joint command needs 7 finite angles (rad), got {q.tolist()}")
    return q
