"""``cell fake DEVICE``: run one protocol-level fake device in the foreground until Ctrl-C.

A technician points their own client code, or the real drivers, at it without hardware:

    cell fake ur --host 127.0.0.57           RTDE 30004, dashboard 29999, script 30003 on that address
    cell fake xela --transport can           an slcan adapter on a pty (prints its path)
    cell fake xela --transport websocket     a xela_server on ws://127.0.0.1:5000 (--host, --ws-port)
    cell fake contactile [--port PATH]       a PTS controller on a pty (PATH: where its symlink goes)
    cell fake robotiq [--port PATH]          a 2F-140 Modbus RTU slave on a pty

The tactile fakes read no contact unless ``--press-n F`` presses their first pad with
F newtons per taxel for 0.5 s of every 2 s. SIGINT and SIGTERM stop the fake cleanly.
"""

import signal
import sys
import threading

from config.loader import load_config, shipped_path
from core.errors import ConfigError

PRESS_PERIOD_S, PRESS_DUTY_S = 2.0, 0.5


def register(subparsers) -> None:
    fake = subparsers.add_parser("fake", help="run a protocol-level fake device until Ctrl-C")
    sub = fake.add_subparsers(dest="fake_device", required=True)

    ur = sub.add_parser("ur", help="fake UR controller (RTDE, dashboard, script, fault port)")
    ur.add_argument("--host", default="127.0.0.2", help="loopback address to bind (127.0.0.N)")
    ur.add_argument("--fault-port", type=int, default=None, help="fault-injection port (default 29990)")
    ur.add_argument("--lifetime-s", type=float, default=0.0, help="exit after this long (0: until Ctrl-C)")
    ur.set_defaults(func=cmd_fake_ur)

    xela = _tactile_parser(sub, "xela", "fake XELA uSkin (slcan adapter or xela_server)")
    xela.add_argument("--transport", choices=("can", "websocket"), default="can")
    xela.add_argument("--host", default="127.0.0.1", help="websocket: address to listen on")
    xela.add_argument("--ws-port", type=int, default=5000, help="websocket: port (0: any free port)")
    xela.add_argument("--port", default=None, help="can: path of the pty symlink (default: a temp path)")

    contactile = _tactile_parser(sub, "contactile", "fake Contactile PTS controller on a pty")
    contactile.add_argument("--port", default=None, help="path of the pty symlink (default: a temp path)")

    robotiq = sub.add_parser("robotiq", help="fake Robotiq 2F-140 (Modbus RTU slave on a pty)")
    robotiq.add_argument("--port", default=None, help="path of the pty symlink (default: a temp path)")
    robotiq.add_argument("--config", default=None, help="config file (default: the shipped sim.yaml)")
    robotiq.set_defaults(func=cmd_fake_robotiq)


def _tactile_parser(sub, kind: str, helptext: str):
    p = sub.add_parser(kind, help=helptext)
    p.add_argument("--config", default=None, help="config file (default: the shipped sim.yaml)")
    p.add_argument("--sensor", default=None, help=f"sensor name in the config (default: the first {kind})")
    p.add_argument("--press-n", type=float, default=0.0, help="periodic press of the first pad, N per taxel")
    p.add_argument("--seed", type=int, default=0)
    p.set_defaults(func=cmd_fake_tactile, kind=kind)
    return p


def cmd_fake_ur(args) -> int:
    from sim_fakes.ur5 import controller

    argv = ["--host", args.host, "--lifetime-s", str(args.lifetime_s)]
    if args.fault_port is not None:
        argv += ["--fault-port", str(args.fault_port)]
    return controller.main(argv)  # installs its own SIGINT/SIGTERM handlers


def cmd_fake_tactile(args) -> int:
    from config.hand_geometry import taxel_layout
    from sim_fakes.tactile import PeriodicPress, no_contact

    config = load_config(args.config or shipped_path("sim"))
    sensor = _sensor(config, args.kind, args.sensor)
    layout = taxel_layout(sensor, config.gripper.finger)
    source = (PeriodicPress(layout, layout.pad_taxels(sensor.pads[0].name), period_s=PRESS_PERIOD_S,
                            duty_s=PRESS_DUTY_S, force_n=args.press_n) if args.press_n > 0 else no_contact(layout))
    fake, where = _tactile_fake(args, sensor, source)
    return _serve(fake, f"fake {args.kind} {sensor.name!r}: {where}")


def _tactile_fake(args, sensor, source):
    if args.kind == "contactile":
        from sim_fakes.tactile import FakeContactile

        fake = FakeContactile(sensor, source, seed=args.seed, link_path=args.port)
        return fake, f"serial port {fake.port}"
    if args.transport == "websocket":
        from sim_fakes.tactile import FakeXelaServer

        fake = FakeXelaServer(sensor, source, key=sensor.server_sensor_key, seed=args.seed, host=args.host,
                              port=args.ws_port)
        return fake, fake.url
    from sim_fakes.tactile import FakeXelaSlcan

    fake = FakeXelaSlcan(sensor, source, seed=args.seed, link_path=args.port)
    return fake, f"slcan serial port {fake.port} (CAN {sensor.can_bitrate} bit/s, board {sensor.xela_board_id})"


def cmd_fake_robotiq(args) -> int:
    from sim_fakes.gripper import FakeRobotiq

    config = load_config(args.config or shipped_path("sim"))
    fake = FakeRobotiq(config.gripper, link_path=args.port)
    return _serve(fake, f"fake Robotiq: Modbus RTU slave {config.gripper.slave_id} on serial port {fake.port}")


def _sensor(config, kind: str, name: str | None):
    sensors = [s for s in config.tactile if s.kind == kind]
    chosen = [s for s in sensors if name in (None, s.name)]
    if not chosen:
        raise ConfigError(f"--sensor {name!r}: no {kind} sensor of that name in the config; "
                          f"choose one of {[s.name for s in sensors]}")
    return chosen[0]


def _serve(fake, where: str) -> int:
    """Run ``fake`` (a context manager) until SIGINT or SIGTERM."""
    stop = threading.Event()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.set())
    with fake:
        print(f"{where} (Ctrl-C stops)", flush=True)
        while not stop.wait(0.5):
            pass
    print("stopped", file=sys.stderr)
    return 0
