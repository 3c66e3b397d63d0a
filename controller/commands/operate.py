"""``cell status [--follow]``, ``cell start|hold|resume|stop|abort|clear|reset|confirm``: operate a
running supervisor over Zenoh from another terminal or another host (docs/operating.md)."""

import getpass
import json
import socket
import threading
import time

from controller.supervisor.states import Command

_HELP = {Command.START: "start the cycle", Command.HOLD: "hold the cell (the robots stop where they are)",
         Command.RESUME: "resume a held cell", Command.STOP: "stop the cycle (robots home, resumable)",
         Command.ABORT: "abort (robots stop and go home)", Command.CLEAR: "clear an aborted cell",
         Command.RESET: "reset a complete or stopped cell", Command.CONFIRM: "answer a pending operator confirmation"}


def _station_options(p) -> None:
    p.add_argument("--config", default=None, help="the supervisor's config (default: the shipped sim.yaml): "
                                                  "its operating section gives the endpoint and cell id")
    p.add_argument("--endpoint", default=None, help="the supervisor's operating endpoint, e.g. tcp/10.0.0.5:7460 "
                                                    "or tls/cell-pc:7460 (default: from --config)")
    p.add_argument("--cell", default=None, help="cell id (default: from --config)")
    p.add_argument("--ca", default="", help="the cell CA (PEM) for tls/ endpoints")
    p.add_argument("--cert", default="", help="this station's certificate (PEM), from `cell certs`")
    p.add_argument("--key", default="", help="this station's private key (PEM)")
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for the link and for a reply")
    p.add_argument("--json", action="store_true", help="print JSON (one object per line)")


def _client(args):
    from config.loader import load_config, shipped_path
    from controller.operating import CellClient
    from drivers.zenoh_config import TlsFiles

    config = load_config(args.config or shipped_path("sim"))
    endpoint = args.endpoint or config.operating.client_endpoint()
    cell = args.cell or config.operating.cell_id or config.name
    tls = TlsFiles(args.ca, args.cert, args.key) if (args.ca or args.cert or args.key) else None
    return CellClient(endpoint, cell, tls, connect_timeout_s=args.timeout)


def _cmd_command(args) -> int:
    source = f"{getpass.getuser()}@{socket.gethostname()}"
    with _client(args) as client:
        reply = client.command(args.command_word, source=source, timeout_s=args.timeout)
    if args.json:
        print(json.dumps(reply.__dict__))
    elif reply.accepted:
        print(f"{reply.command}: accepted; the cell is {reply.state} ({reply.latency_s * 1000:.0f} ms)")
    else:
        print(f"{reply.command}: refused: {reply.reason}")
    return 0 if reply.accepted else 1


def describe(status: dict) -> str:
    """One line for people."""
    progress = status.get("progress") or {}
    parts = [f"#{status.get('seq')}", status.get("state", "?")]
    if status.get("phase"):
        done = len(progress.get("done", []))
        parts.append(f"phase {status['phase']} ({done}/{len(progress.get('phases', []))} done)")
    if progress.get("actions"):
        parts.append("actions " + ", ".join(f"{k} {v}" for k, v in sorted(progress["actions"].items())))
    if status.get("reason") and status.get("state") in ("holding", "held", "stopping", "stopped", "aborting",
                                                         "aborted"):
        parts.append(f"reason: {status['reason']}")
    if status.get("confirm"):
        parts.append(f"CONFIRM NEEDED: {status['confirm']} (`cell confirm`)")
    if status.get("last_error"):
        parts.append(f"last error: {status['last_error']}")
    bad = [n for n, h in (status.get("health") or {}).items() if not h.get("ok")]
    if bad:
        parts.append("unhealthy: " + ", ".join(bad))
    return "  ".join(parts)


def _cmd_status(args) -> int:
    from controller.operating import StatusFollower
    from core.errors import DeviceTimeout

    emit = (lambda obj: print(json.dumps(obj), flush=True)) if args.json else None
    with _client(args) as client:
        if not args.follow:
            status = client.status(timeout_s=args.timeout)
            if status is None:
                raise DeviceTimeout(f"no status from cell {client.cell_id!r} at {client.endpoint} within "
                                    f"{args.timeout} s (a viewer's or operator's certificate is needed on TLS)")
            print(json.dumps(status) if args.json else describe(status))
            return 0
        follower, lock, stop = StatusFollower(), threading.Lock(), threading.Event()

        def show(status):
            with lock:
                visible, note = follower.accept(status)
                if note:
                    (emit or print)({"note": note} if emit else f"-- {note}")
                if visible:
                    (emit or print)(status if emit else describe(status))
                    if args.until_final and status.get("state") in ("complete", "stopped", "aborted"):
                        stop.set()

        def alive(name, up):
            with lock:
                (emit or print)({"alive": name, "up": up} if emit else f"{'+' if up else '-'} {name}")

        client.follow(show, alive)
        current = client.status(timeout_s=args.timeout)
        if current is not None:
            show(current)
        end = None if args.seconds is None else time.monotonic() + args.seconds
        try:
            while not stop.wait(0.1) and (end is None or time.monotonic() < end):
                pass
        except KeyboardInterrupt:
            pass
    return 0


def register(sub) -> None:
    status = sub.add_parser("status", help="the running cell's status over Zenoh (--follow: live)")
    _station_options(status)
    status.add_argument("--follow", action="store_true", help="keep printing every status and liveliness change")
    status.add_argument("--seconds", type=float, default=None, help="with --follow: stop after S seconds")
    status.add_argument("--until-final", action="store_true", help="with --follow: stop once the cycle ends")
    status.set_defaults(func=_cmd_status)
    for command, helptext in _HELP.items():
        p = sub.add_parser(command.value, help=f"{helptext}, over Zenoh")
        _station_options(p)
        p.set_defaults(func=_cmd_command, command_word=command.value)
