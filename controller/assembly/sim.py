"""``cell run --sim``: the simulated world behind the same client stacks as the real cell.

- the UR5: the real ur_rtde client (``UR5RTDEArm`` behind ``SafeArm``) against the fake UR
  controller, a child process on its own loopback address;
- the Panda: the real Zenoh client against the Panda bridge process (sim backend), a child;
- the gripper and taxels: the real pymodbus, python-can/slcan and pyserial drivers against
  the byte-level fakes on ptys (``ProtocolCell``), whose forces come from the simulated world;
- the camera: the simulated RGB-D camera (the real one is a USB device on this host, behind
  the same ``RGBDCamera`` interface).
``ArmMirror`` copies both arms' reported joints into the ``SimCell``, so touches, grasps and
views all act on one world: the UR5's contact force goes back to the fake controller (which
protective-stops on it), the fake Robotiq's goals are carried out by the world's jaws, and
the tactile fakes stream the world's own taxel model. ``supervisor.sim_time_scale`` makes the
fakes' programmed moves that much faster than real time; robot time is the world's clock. This object owns the child processes and the fakes and stops
them on ``close()`` (also after a failed start, Ctrl-C or SIGTERM, through the supervisor).

Ground truth stays behind ``oracle`` (``sim_fakes.world``'s objects), for scoring and the
report only; the phases never read it.
"""

import socket
import threading
from pathlib import Path

from config.schema import CellConfig
from controller.assembly import arms
from controller.assembly.cell import AssembledCell
from controller.assembly.mirror import ArmMirror, MirrorLink
from controller.assembly.sim_world import SimulatedWorld
from controller.assembly.tactile import gripper, tactile_sensors
from drivers.interfaces import Health
from sim_fakes.panda import SimBridgeProcess
from sim_fakes.protocol_cell import ProtocolCell
from sim_fakes.ur5 import FakeURProcess

RTDE_PORT = 30004
CHILD_LIFETIME_S = 4 * 3600.0  # children end by themselves even if this process is killed -9


def free_loopback_host(first: int = 100, last: int = 250) -> str:
    """A 127.0.0.N on which nothing listens on the RTDE port (the fake UR's ports are fixed)."""
    for n in range(first, last + 1):
        host = f"127.0.0.{n}"
        with socket.socket() as s:
            try:
                s.bind((host, RTDE_PORT))
            except OSError:
                continue
        return host
    raise OSError(f"no free loopback address 127.0.0.{first}-{last} for the fake UR controller")


def _process_health(name: str, process) -> Health:
    code = process.poll() if process is not None else None
    if process is None:
        return Health(False, "not started", name)
    if code is not None:
        return Health(False, "exited", f"{name} exited with code {code}")
    return Health(True, "running")


class SimulatedCell(SimulatedWorld):
    """The ``CellDevices`` of ``cell run --sim``; ``oracle`` is the world's ground truth."""

    def __init__(self, config: CellConfig, seed: int, *, log_dir: Path, ur5_host: str | None = None):
        super().__init__(config, seed)
        self.log_dir = Path(log_dir)
        self.time_scale = config.supervisor.sim_time_scale
        self.world_lock = threading.Lock()
        self.protocol = ProtocolCell(self.sim, seed=seed, world_jaws=True, world_lock=self.world_lock,
                                     time_scale=self.time_scale)
        self.ur_host = ur5_host or free_loopback_host()
        self.ur_process = self._fake_ur()
        self.bridge = self._bridge()
        self.cell: AssembledCell | None = None
        self.mirror: ArmMirror | None = None
        self._force_link = None
        self._started: list[str] = []  # what start() opened, closed in reverse

    def _fake_ur(self, q0=None) -> FakeURProcess:
        contact = self.config.simulation.contact
        return FakeURProcess(self.ur_host, lifetime_s=CHILD_LIFETIME_S, model=self.config.ur5.model,
                             external_contact=True, time_scale=self.time_scale, q0=q0,
                             pstop_force_n=contact.ur5_protective_stop_force_n,
                             force_error=(contact.ur5_force_noise_n, contact.ur5_force_offset_n, self.seed * 13 + 1))

    def _bridge(self, endpoint: str | None = None, key_prefix: str | None = None, q0=None) -> SimBridgeProcess:
        extra = ("--time-scale", str(self.time_scale))
        if q0 is not None:
            extra += ("--q0", *(repr(float(v)) for v in q0))
        return SimBridgeProcess(endpoint, key_prefix=key_prefix, max_seconds=CHILD_LIFETIME_S,
                                log_path=self.log_dir / "panda_bridge.log", extra_args=extra)

    # devices as the phases see them
    @property
    def ur5(self):
        return self.cell.ur5

    @property
    def panda(self):
        return self.cell.panda

    @property
    def gripper(self):
        return self.cell.gripper

    @property
    def tactile(self):
        return self.cell.tactile

    @property
    def camera(self):
        return self.cell.camera

    def start(self) -> None:
        """The world, the fakes and both child processes, then the real drivers connected to them."""
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.sim.__enter__()  # the mirrored arms, the jaws and the camera
        self._started.append("world")
        self.protocol.__enter__()
        self._started.append("fakes")
        self.bridge.start()
        self.ur_process.start()
        self._force_link = self.ur_process.force_link()
        wired = self.protocol.config()
        self.cell = AssembledCell(
            ur5=arms.ur5(wired, host=self.ur_host, remote_control_check=False),  # the fake is always remote
            panda=arms.panda(wired, endpoint=self.bridge.endpoint, key_prefix=self.bridge.key_prefix,
                             connect_timeout_s=max(wired.panda.connect_timeout_s, 30.0)),
            gripper=gripper(wired), tactile=tactile_sensors(wired), camera=self.sim.camera,
            homes={"ur5": wired.supervisor.ur5_home_q, "panda": wired.supervisor.panda_home_q},
            extra_health={"fake UR controller": lambda: _process_health("fake UR controller", self.ur_process.proc),
                          "panda bridge": lambda: _process_health("panda bridge", self.bridge.process)})
        self.cell.start()
        ur5_driver = self.cell.ur5.arm
        self.mirror = ArmMirror(
            [MirrorLink(self.cell.ur5, self.sim.ur5, on_force=self._force_link,
                        paced_in_wall_time=lambda: ur5_driver.streaming),
             MirrorLink(self.cell.panda, self.sim.panda)],
            self.sim.clock, world_lock=self.world_lock, time_scale=self.time_scale).start()
        self.protocol.robotiq.before_jaws = self.mirror.step

    def recover(self) -> None:
        """Before a resume: bring back a child process that died (the simulated counterpart of the
        technician restarting the controller), where the world's arm stands, then reconnect the
        drivers whose health is bad."""
        if self.ur_process.proc is None or self.ur_process.proc.poll() is not None:
            self.ur_process.stop()
            self.ur_process = self._fake_ur(q0=self.sim.ur5.joint_state().q).start()
            if self._force_link is not None:
                self._force_link.close()
            self._force_link = self.ur_process.force_link()
            self.mirror.links[0].on_force = self._force_link
        if self.bridge.process is None or self.bridge.process.poll() is not None:
            self.bridge = self._bridge(self.bridge.endpoint, self.bridge.key_prefix,
                                       q0=self.sim.panda.joint_state().q).start()
        self.cell.recover()

    def health(self) -> dict[str, Health]:
        if self.cell is None:
            return {}
        health = self.cell.health()
        if self.mirror is not None and self.mirror.errors:
            health["world mirror"] = Health(True, "lagging", self.mirror.last_error, {"errors": self.mirror.errors})
        return health

    def stop_motion(self) -> None:
        if self.cell is not None:
            self.cell.stop_motion()

    def safe_home(self) -> None:
        if self.cell is not None:
            self.cell.safe_home()

    def close(self) -> None:
        if self.mirror is not None:
            self.mirror.stop()
        if self.cell is not None:
            self.cell.close()
        if self._force_link is not None:
            self._force_link.close()
            self._force_link = None
        self.ur_process.stop()
        self.bridge.terminate()
        if "fakes" in self._started:
            self.protocol.__exit__(None, None, None)
        if "world" in self._started:
            self.sim.__exit__(None, None, None)
        self._started.clear()
