"""A fake UR5 controller process: RTDE (30004), dashboard (29999) and script (30003)
servers on one loopback address, a kinematic UR arm (``--model``, default ur5e) stepping at
its model's RTDE rate (CB3 125 Hz, e-Series 500 Hz), and a fault port. A CB3 asked for more
than 125 Hz streams at 125 Hz (the real controller's answer to that is unverified).

    python -m sim_fakes.ur5.controller --host 127.0.0.2 [--lifetime-s 120]

serves until SIGTERM (or ``--lifetime-s``), so the unmodified ur_rtde client (or any
RTDE client) can be pointed at it. One thread runs everything: ``select`` with
microsecond timeouts between ticks, so no locks are needed. It prints ``ready`` on
stdout once listening and logs to stderr.

Fault port (default 29990, one text line per request, one line back):
``state`` (JSON), ``drop S`` (reset every connection and refuse new ones for S s),
``stall S`` (stop reading and writing for S s; 0 = until ``resume``), ``resume``,
``pstop``, ``estop``, ``estop_release``, ``unlock_delay S``, ``force FX FY FZ`` (with
``--external-contact``: the contact force on the arm, N in its base frame, judged from the
next tick on: the simulated world lives in the process that mirrors this arm), ``quit``.
Protocol coverage and fault behaviour: docs/ur5.md.
"""

import argparse
import json
import os
import re
import selectors
import signal
import socket
import struct
import sys
import time

from config.ur_models import UR_MODELS
from sim_fakes.ur5 import rtde_wire as wire
from sim_fakes.ur5.rtde_wire import Package
from sim_fakes.ur5.state import FakeURController
from sim_fakes.ur5.dashboard import WELCOME, answer

RTDE_PORT, DASHBOARD_PORT, SCRIPT_PORT, FAULT_PORT = 30004, 29999, 30003, 29990
MAX_CATCHUP_TICKS = 5  # after a late wake-up, run at most this many ticks before re-phasing
CONTROL_DROP_DELAY_NS = 150_000_000  # see _drop
PARENT_CHECK_NS = 200_000_000
MAX_BACKLOG_BYTES = 1 << 20  # a client this far behind in reading is dropped
_PROGRAM_END = re.compile(r"^end[ \t\r]*$", re.MULTILINE)


class Conn:
    """One accepted connection and its protocol state."""

    def __init__(self, sock: socket.socket, kind: str):
        self.sock, self.kind = sock, kind
        self.inbuf, self.outbuf = b"", b""
        self.deframer = wire.Deframer()
        self.out_recipe: wire.Recipe | None = None
        self.in_recipes: dict[int, wire.Recipe] = {}
        self.started = False
        self.period_ticks = 1
        self.closing = False


class FakeURServer:
    """Sockets, the model-rate tick and fault injection around a ``FakeURController``."""

    def __init__(self, host: str, controller: FakeURController, *, fault_port: int = FAULT_PORT,
                 lifetime_s: float = 0.0, mute: bool = False):
        self.host, self.ctrl = host, controller
        self.sel = selectors.SelectSelector()  # select(): microsecond timeouts (epoll: milliseconds)
        self.dt_ns = int(round(controller.dt * 1e9))
        self.listeners: dict[str, socket.socket] = {}
        self.conns: list[Conn] = []
        self.deadline_ns = time.monotonic_ns() + int(lifetime_s * 1e9) if lifetime_s > 0 else None
        self.stalled_until_ns: float | None = float("inf") if mute else None
        self.dropped_until_ns: int | None = None
        self._control_drop: tuple[int, list] | None = None  # (when, control-interface links) of a drop
        self.quit = False
        self.parent_pid: int | None = None  # set: exit when that process is gone (see watch_parent)
        self._parent_check_ns = 0
        self.fault_listener = self._listen(fault_port)
        self.sel.register(self.fault_listener, selectors.EVENT_READ, ("accept", "fault"))
        self._open_listeners()

    # -- sockets -----------------------------------------------------------------------
    def _listen(self, port: int) -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        s.bind((self.host, port))
        s.listen(16)
        s.setblocking(False)
        return s

    def _open_listeners(self) -> None:
        for kind, port in (("rtde", RTDE_PORT), ("dash", DASHBOARD_PORT), ("script", SCRIPT_PORT)):
            self.listeners[kind] = self._listen(port)
            if not self.stalled:
                self.sel.register(self.listeners[kind], selectors.EVENT_READ, ("accept", kind))

    @property
    def stalled(self) -> bool:
        return self.stalled_until_ns is not None

    def _accept(self, kind: str) -> None:
        listener = self.fault_listener if kind == "fault" else self.listeners[kind]
        try:
            sock, _ = listener.accept()
        except BlockingIOError:
            return
        sock.setblocking(False)
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        conn = Conn(sock, kind)
        self.conns.append(conn)
        self.sel.register(sock, selectors.EVENT_READ, ("conn", conn))
        if kind == "dash":
            self._send(conn, (WELCOME + "\n").encode())

    def _close(self, conn: Conn, *, reset: bool = False) -> None:
        if conn in self.conns:
            self.conns.remove(conn)
        try:
            self.sel.unregister(conn.sock)
        except (KeyError, ValueError):
            pass
        if reset:  # RST instead of FIN, as when a cable is pulled and the peer reboots
            conn.sock.setsockopt(socket.SOL_SOCKET, socket.SO_LINGER, struct.pack("ii", 1, 0))
        conn.sock.close()

    def _send(self, conn: Conn, data: bytes) -> None:
        conn.outbuf += data
        try:
            sent = conn.sock.send(conn.outbuf)
        except BlockingIOError:
            sent = 0
        except OSError:
            self._close(conn)
            return
        conn.outbuf = conn.outbuf[sent:]
        if len(conn.outbuf) > MAX_BACKLOG_BYTES:
            print(f"fake_ur_controller: dropped a {conn.kind} client {len(conn.outbuf)} bytes behind in reading",
                  file=sys.stderr)
            self._close(conn)
        elif conn.outbuf and not self.stalled:
            self.sel.modify(conn.sock, selectors.EVENT_READ | selectors.EVENT_WRITE, ("conn", conn))

    def _readable(self, conn: Conn, mask: int) -> None:
        if mask & selectors.EVENT_WRITE:
            self._send(conn, b"")
            if not conn.outbuf and conn in self.conns:
                self.sel.modify(conn.sock, selectors.EVENT_READ, ("conn", conn))
        if not mask & selectors.EVENT_READ:
            return
        try:
            data = conn.sock.recv(65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            data = b""
        if not data:
            self._close(conn)
            return
        getattr(self, f"_on_{conn.kind}")(conn, data)

    # -- protocols ---------------------------------------------------------------------
    def _on_rtde(self, conn: Conn, data: bytes) -> None:
        for ptype, payload in conn.deframer.feed(data):
            if ptype == Package.DATA_PACKAGE:
                recipe = conn.in_recipes.get(payload[0]) if payload else None
                if recipe is not None and len(payload) - 1 == recipe.struct.size:
                    self.ctrl.apply_inputs(recipe.unpack(payload[1:]), time.monotonic_ns())
            elif ptype == Package.REQUEST_PROTOCOL_VERSION:
                version = struct.unpack(">H", payload[:2])[0] if len(payload) >= 2 else 1
                self._send(conn, wire.frame(ptype, bytes([1 if version in (1, 2) else 0])))
            elif ptype == Package.GET_URCONTROL_VERSION:
                self._send(conn, wire.frame(ptype, struct.pack(">IIII", *self.ctrl.version)))
            elif ptype == Package.SETUP_OUTPUTS:
                self._setup(conn, payload, inputs=False)
            elif ptype == Package.SETUP_INPUTS:
                self._setup(conn, payload, inputs=True)
            elif ptype in (Package.START, Package.PAUSE):
                ok = ptype == Package.PAUSE or conn.out_recipe is not None or conn.in_recipes
                conn.started = ptype == Package.START and bool(ok)
                self._send(conn, wire.frame(ptype, bytes([1 if ok else 0])))

    def _setup(self, conn: Conn, payload: bytes, *, inputs: bool) -> None:
        frequency = 500.0
        if not inputs:
            frequency, payload = struct.unpack(">d", payload[:8])[0], payload[8:]
        names = wire.parse_names(payload)
        types = [wire.variable_type(n, inputs=inputs) for n in names]
        if any(t is None for t in types):
            missing = [n for n, t in zip(names, types) if t is None]
            print(f"fake_ur_controller: NOT_FOUND {missing}", file=sys.stderr)
        recipe_id = len(conn.in_recipes) + 1 if inputs else 1
        if all(types):
            recipe = wire.Recipe(recipe_id, names, types)
            if inputs:
                conn.in_recipes[recipe_id] = recipe
            else:
                conn.out_recipe = recipe
                conn.period_ticks = max(1, round(1.0 / (max(frequency, 1e-3) * self.ctrl.dt)))
        self._send(conn, wire.setup_reply(recipe_id, types, inputs=inputs))

    def _on_dash(self, conn: Conn, data: bytes) -> None:
        conn.inbuf += data
        while b"\n" in conn.inbuf:
            line, conn.inbuf = conn.inbuf.split(b"\n", 1)
            text = line.decode("utf-8", "replace")
            self._send(conn, (answer(self.ctrl, text) + "\n").encode())
            if text.strip().lower() == "quit":
                self._close(conn)
                return

    def _on_script(self, conn: Conn, data: bytes) -> None:
        conn.inbuf += data
        text = conn.inbuf.decode("utf-8", "replace")
        m = _PROGRAM_END.search(text)
        while m and "def " in text[:m.start()]:
            message = self.ctrl.upload_script(text[:m.end()])
            print(f"fake_ur_controller: {message}", file=sys.stderr)
            text = text[m.end():]
            m = _PROGRAM_END.search(text)
        conn.inbuf = text.encode()

    def _on_fault(self, conn: Conn, data: bytes) -> None:
        conn.inbuf += data
        while b"\n" in conn.inbuf:
            line, conn.inbuf = conn.inbuf.split(b"\n", 1)
            self._send(conn, (self._fault(line.decode().split()) + "\n").encode())

    def _fault(self, words: list[str]) -> str:
        if not words:
            return "error: empty request"
        verb, arg = words[0], float(words[1]) if len(words) > 1 else 0.0
        now = time.monotonic_ns()
        if verb == "state":
            return json.dumps(dict(self.ctrl.status(), stalled=self.stalled, dropped=self.dropped_until_ns is not None,
                                   clients=sum(c.kind != "fault" for c in self.conns)))
        if verb == "drop":
            self._drop(now + int(arg * 1e9))
        elif verb == "stall":
            self._set_stalled(now + int(arg * 1e9) if arg > 0 else float("inf"))
        elif verb == "resume":
            self._set_stalled(None)
        elif verb == "pstop":
            self.ctrl.protective_stop("injected from the fault port")
        elif verb == "estop":
            self.ctrl.emergency_stop()
        elif verb == "estop_release":
            self.ctrl.release_emergency_stop()
        elif verb == "force":
            if len(words) != 4 or self.ctrl.external_force is None:
                return "error: force takes FX FY FZ (N), and only with --external-contact"
            self.ctrl.external_force[:] = [float(w) for w in words[1:]]
        elif verb == "unlock_delay":
            self.ctrl.pstop_unlock_delay_s = arg
        elif verb == "quit":
            self.quit = True
        else:
            return f"error: unknown request {verb!r}"
        return "ok"

    # -- faults ------------------------------------------------------------------------
    def _drop(self, until_ns: int) -> None:
        """Reset every link; the control interfaces' RTDE sockets CONTROL_DROP_DELAY_NS later.

        ur_rtde 1.6.5 can segfault when its control socket is torn down by its receive
        thread while the main thread is inside servoJ (seen once in a full test run).
        Resetting the data streams first lets the client see the drop and stop sending
        before its control socket goes, so the test exercises the driver, not that race.
        """
        control = [c for c in self.conns if c.kind == "rtde" and c.in_recipes]
        for conn in [c for c in self.conns if c.kind != "fault" and c not in control]:
            self._close(conn, reset=True)
        self._control_drop = (time.monotonic_ns() + CONTROL_DROP_DELAY_NS, control)
        for listener in self.listeners.values():
            try:
                self.sel.unregister(listener)
            except (KeyError, ValueError):
                pass
            listener.close()
        self.listeners.clear()
        self.dropped_until_ns = until_ns

    def _set_stalled(self, until_ns: float | None) -> None:
        was, self.stalled_until_ns = self.stalled, until_ns
        if was == self.stalled:
            return
        socks = [(c.sock, ("conn", c)) for c in self.conns if c.kind != "fault"]
        socks += [(s, ("accept", kind)) for kind, s in self.listeners.items()]
        for sock, data in socks:
            if self.stalled:
                self.sel.unregister(sock)
            else:
                self.sel.register(sock, selectors.EVENT_READ | selectors.EVENT_WRITE, data)

    def _expire_faults(self, now: int) -> None:
        if self._control_drop and now >= self._control_drop[0]:
            for conn in self._control_drop[1]:
                if conn in self.conns:
                    self._close(conn, reset=True)
            self._control_drop = None
        if self.stalled and now >= self.stalled_until_ns:
            self._set_stalled(None)
        if self.dropped_until_ns is not None and now >= self.dropped_until_ns:
            self.dropped_until_ns = None
            self._open_listeners()

    # -- the loop ------------------------------------------------------------------------
    def _broadcast(self) -> None:
        cache = {}
        for conn in list(self.conns):
            if conn.kind != "rtde" or not conn.started or conn.out_recipe is None:
                continue
            if self.ctrl.ticks % conn.period_ticks:
                continue
            values = []
            for name in conn.out_recipe.names:
                if name not in cache:
                    cache[name] = self.ctrl.output(name)
                values.append(cache[name])
            self._send(conn, wire.frame(Package.DATA_PACKAGE, conn.out_recipe.pack(values)))

    def watch_parent(self) -> None:
        """Exit when the process that started this one dies. Not PR_SET_PDEATHSIG: that fires
        when the parent's starting *thread* ends, and the supervisor starts its cell from a
        worker thread that ends once the cell is up."""
        self.parent_pid = os.getppid()

    def _check_parent(self, now: int) -> None:
        if self.parent_pid is None or now < self._parent_check_ns:
            return
        self._parent_check_ns = now + PARENT_CHECK_NS
        if os.getppid() != self.parent_pid:  # re-parented: the parent is gone
            print("fake_ur_controller: parent process gone, exiting", file=sys.stderr)
            self.quit = True

    def serve(self) -> None:
        next_tick = time.monotonic_ns()
        while not self.quit:
            now = time.monotonic_ns()
            for key, mask in self.sel.select(max(0, next_tick - now) / 1e9):
                action, obj = key.data
                if action == "accept":
                    self._accept(obj)
                else:
                    self._readable(obj, mask)
            now = time.monotonic_ns()
            ticks = 0
            while now >= next_tick and ticks < MAX_CATCHUP_TICKS:
                self.ctrl.tick(now)
                next_tick += self.dt_ns
                ticks += 1
            if now >= next_tick:  # far behind (the host was busy): re-phase instead of bursting
                next_tick = now + self.dt_ns
            if ticks and not self.stalled:
                self._broadcast()
            self._expire_faults(now)
            self._check_parent(now)
            if self.deadline_ns is not None and now > self.deadline_ns:
                print("fake_ur_controller: lifetime over, exiting", file=sys.stderr)
                self.quit = True
        for conn in list(self.conns):
            self._close(conn)


def _world_contact(seed: int | None) -> dict:
    """Controller keywords for contact with the simulated world (none without a seed)."""
    if seed is None:
        return {}
    from config.loader import load_config, shipped_path
    from sim_fakes.ur5.world_mirror import world_contact
    from sim_fakes.world import SimCell

    config = load_config(shipped_path("sim"))
    cell = SimCell(config, seed)
    cell.ur5.connect()
    return {"contact": world_contact(cell), "protective_stop_force_n": config.simulation.contact.ur5_protective_stop_force_n}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--host", default="127.0.0.2", help="loopback address to bind (127.0.0.N)")
    p.add_argument("--fault-port", type=int, default=FAULT_PORT)
    p.add_argument("--lifetime-s", type=float, default=0.0, help="exit after this long (0: until SIGTERM)")
    p.add_argument("--exit-with-parent", action="store_true", help="exit when the parent process dies")
    p.add_argument("--pstop-unlock-delay-s", type=float, default=5.0,
                   help="how long after a protective stop it may be unlocked (PolyScope: 5 s)")
    p.add_argument("--mute", action="store_true", help="accept connections but never answer (a hung controller)")
    p.add_argument("--rt-priority", type=int, default=0, help="SCHED_FIFO priority for the tick (0: normal)")
    p.add_argument("--local-mode", action="store_true", help="the pendant is in Local mode (not remote control)")
    p.add_argument("--model", default="ur5e", choices=sorted(UR_MODELS),
                   help="the arm it plays: RTDE rate (CB3 125 Hz, e-Series 500 Hz), versions, kinematics")
    p.add_argument("--world-seed", type=int, default=None,
                   help="check the arm against the simulated cell of this seed (protective stop, TCP force)")
    p.add_argument("--external-contact", action="store_true",
                   help="the contact force comes from the fault port's `force` (a world in another process)")
    p.add_argument("--pstop-force-n", type=float, default=None,
                   help="with --external-contact: the force limit of a protective stop (N, default 50)")
    p.add_argument("--force-noise-n", type=float, default=0.0,
                   help="actual_TCP_force: per-axis noise of the force estimate (N, std; default 0)")
    p.add_argument("--force-offset-n", type=float, default=0.0,
                   help="actual_TCP_force: a fixed offset of this size (N) in a seeded direction (default 0)")
    p.add_argument("--force-seed", type=int, default=0, help="seed of the force estimate's error")
    p.add_argument("--q0", type=float, nargs=6, default=None, metavar="RAD",
                   help="joint positions at start (rad; default: the home posture), e.g. after a restart")
    p.add_argument("--time-scale", type=float, default=1.0,
                   help="simulated robot seconds per wall second for programmed moves (default 1)")
    args = p.parse_args(argv)
    if args.rt_priority > 0:
        try:
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(args.rt_priority))
        except (PermissionError, OSError) as e:
            print(f"fake_ur_controller: SCHED_FIFO not permitted ({e}); running normally", file=sys.stderr)
    if args.external_contact and args.world_seed is not None:
        p.error("--external-contact and --world-seed both give the contact force: choose one")
    contact = {"external_contact": True} if args.external_contact else _world_contact(args.world_seed)
    if args.external_contact and args.pstop_force_n is not None:
        contact["protective_stop_force_n"] = args.pstop_force_n
    start = {"q0": args.q0} if args.q0 is not None else {}
    if args.force_noise_n or args.force_offset_n:
        from sim_fakes.world.force_reading import TCPForceError
        start["force_error"] = TCPForceError(args.force_noise_n, args.force_offset_n, args.force_seed)
    ctrl = FakeURController(model=args.model, pstop_unlock_delay_s=args.pstop_unlock_delay_s,
                            time_scale=args.time_scale, **start, **contact)
    ctrl.remote_control = not args.local_mode
    server = FakeURServer(args.host, ctrl,
                          fault_port=args.fault_port, lifetime_s=args.lifetime_s, mute=args.mute)
    if args.exit_with_parent:
        server.watch_parent()
    signal.signal(signal.SIGTERM, lambda *_: setattr(server, "quit", True))
    signal.signal(signal.SIGINT, lambda *_: setattr(server, "quit", True))
    print("ready", flush=True)
    print(f"fake UR controller on {args.host}: RTDE {RTDE_PORT}, dashboard {DASHBOARD_PORT}, "
          f"script {SCRIPT_PORT}, faults {args.fault_port}", flush=True)
    server.serve()
    return 0


if __name__ == "__main__":
    sys.exit(main())
