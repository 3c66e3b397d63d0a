"""``cell bridge panda``: run the Panda bridge process (docs/panda_bridge.md).

``cell bridge panda --backend sim|libfranka [--endpoint tcp/127.0.0.1:PORT]
[--config FILE] [--max-seconds S] [--camera]`` serves until SIGTERM or SIGINT (or
``--max-seconds``, which tests use as a self-destruct deadline). This module is
where the sim backend (sim_fakes) is plugged into the bridge core (drivers), since
drivers never import sim_fakes.
"""

import logging
import signal
import threading

from config.loader import load_config, shipped_path
from core.errors import ConfigError


def register(subparsers) -> None:
    bridge = subparsers.add_parser("bridge", help="robot bridge processes")
    sub = bridge.add_subparsers(dest="bridge_command", required=True)
    panda = sub.add_parser("panda", help="serve the Franka Panda over Zenoh (libfranka or simulated)")
    panda.add_argument("--backend", choices=("sim", "libfranka"), required=True)
    panda.add_argument("--endpoint", default=None, help="Zenoh listen endpoint (default: panda.bridge_endpoint)")
    panda.add_argument("--config", default=None, help="config file (default: shipped sim.yaml / cell.yaml)")
    panda.add_argument("--key-prefix", default=None, help="key prefix (default: panda.key_prefix)")
    panda.add_argument("--rate", type=float, default=None, help="state rate in Hz (default: panda.state_rate_hz)")
    panda.add_argument("--robot-ip", default=None, help="libfranka: robot address (default: panda.robot_ip)")
    panda.add_argument("--no-realtime", action="store_true",
                       help="libfranka: RealtimeConfig.kIgnore (no real-time kernel; for bench tests only)")
    panda.add_argument("--camera", action="store_true", help="sim: serve camera captures too")
    panda.add_argument("--time-scale", type=float, default=1.0,
                       help="sim: simulated robot seconds per wall second (default 1)")
    panda.add_argument("--q0", type=float, nargs=7, default=None, metavar="RAD",
                       help="sim: joint positions at start (rad; default: the ready pose)")
    panda.add_argument("--max-seconds", type=float, default=None, help="exit after this long (s)")
    panda.set_defaults(func=cmd_bridge_panda)


def cmd_bridge_panda(args) -> int:
    from drivers.panda import PandaBridge

    config = load_config(args.config or shipped_path("sim" if args.backend == "sim" else "cell"))
    panda = config.panda
    rate = panda.state_rate_hz if args.rate is None else args.rate
    if rate < 100:
        raise ConfigError(f"--rate {rate}: the state must be published at >= 100 Hz")
    if args.max_seconds is not None and args.max_seconds <= 0:
        raise ConfigError(f"--max-seconds {args.max_seconds}: give a positive duration")
    options = _options(args, config, rate)
    backend, model = _backend(args, config)
    bridge = PandaBridge(backend, model, options)  # refuses a forbidden listen address first
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    stop = threading.Event()
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda *_: stop.set())
    bridge.run(stop)
    return 0


def _options(args, config, rate: float):
    """The bridge's options; its own envelope holds the config's Panda limits (docs/safety.md)."""
    from drivers.panda import BridgeEnvelope, BridgeOptions
    from drivers.zenoh_config import TlsFiles

    panda = config.panda
    return BridgeOptions(endpoint=args.endpoint or panda.bridge_endpoint,
                         key_prefix=args.key_prefix or panda.key_prefix, state_rate_hz=rate,
                         max_tcp_speed_m_s=panda.max_tcp_speed_m_s, lease_s=panda.link_lease_s,
                         tls=TlsFiles(panda.tls_root_ca, panda.tls_certificate, panda.tls_private_key),
                         max_seconds=args.max_seconds, supervisor_cn=panda.supervisor_cert_cn,
                         envelope=BridgeEnvelope(config))


def _backend(args, config):
    """The backend named on the command line, its motion limits and the Panda model."""
    from planning.kinematics import load_panda
    from planning.trajectories import MotionLimits

    lim = config.panda.joint_limits
    model = load_panda(q_min=lim.q_min, q_max=lim.q_max, dq_max=lim.dq_max)
    limits = MotionLimits(lim.dq_max, lim.ddq_max, lim.dddq_max, lim.q_min, lim.q_max, model.joint_names)
    if args.backend == "sim":
        from sim_fakes.panda import SimPandaBackend

        return SimPandaBackend(config, limits, servo_timeout_s=config.panda.servo_timeout_s,
                               camera=args.camera, time_scale=args.time_scale, q0=args.q0), model
    from drivers.panda import LibfrankaBackend

    return LibfrankaBackend(args.robot_ip or config.panda.robot_ip, limits,
                            servo_timeout_s=config.panda.servo_timeout_s, realtime=not args.no_realtime), model
