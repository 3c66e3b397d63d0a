"""The simulated cell's gripper and tactile fingers behind their protocol-level fakes.

``ProtocolCell(cell)`` puts a fake Robotiq (Modbus RTU on a pty) in front of
the simulated world, and one fake XELA / Contactile device per configured
sensor whose forces come from a ``SimTactileSensor`` of the same world: a
simulated touch becomes real bytes, which the real drivers decode. A world query costs ~2.5 ms in a cluttered scene, so the
fakes stream at most ``max_rate_hz`` (the config's rates are lowered to match,
or the Contactile driver would ask for 1000 Hz). The fingers
sit where the fake gripper's jaws are (``robotiq.width_m``), so closing the
real driver on an object presses the simulated taxels. ``config()`` is the
cell's configuration with ports and transports pointing at the fakes.
"""

from config.hand_geometry import T_gripper_finger
from config.schema import CellConfig
from sim_fakes.gripper import FakeRobotiq, world_touch_probe
from sim_fakes.tactile import FakeContactile, FakeXelaServer, FakeXelaSlcan
from sim_fakes.world import SimTactileSensor


class ProtocolCell:
    """Fakes wired to a ``SimCell`` (anything with config, world, clock and T_world_gripper())."""

    def __init__(self, cell, *, xela_transport: str = "can", time_scale: float = 1.0, max_rate_hz: int = 100,
                 seed: int = 0):
        self.cell = cell
        c: CellConfig = cell.config
        self.robotiq = FakeRobotiq(c.gripper, touching=world_touch_probe(cell.world, cell.T_world_gripper, c.gripper),
                                   time_scale=time_scale)
        self.fingers, self.fakes, self._updates = {}, {}, {}
        sim = c.simulation
        for k, sensor in enumerate(c.tactile):
            finger = SimTactileSensor(sensor, c.gripper.finger, cell.world, self._finger_pose(sensor.finger),
                                      cell.clock, stiffness_n_per_m=sim.taxel_stiffness_n_per_m,
                                      noise_n=0.0, seed=seed + k)
            self.fingers[sensor.name] = finger
            rate = min(int(sensor.rate_hz), max_rate_hz)
            sensor = sensor.model_copy(update={"rate_hz": rate})
            if sensor.kind == "contactile":
                fake = FakeContactile(sensor, finger.contact_forces, seed=seed + k)
                update = {"transport": "serial", "port": fake.port}
            elif xela_transport == "websocket":
                fake = FakeXelaServer(sensor, finger.contact_forces, seed=seed + k)
                update = {"transport": "websocket", "websocket_url": fake.url}
            else:
                fake = FakeXelaSlcan(sensor, finger.contact_forces, seed=seed + k)
                update = {"transport": "can", "can_interface": "slcan", "port": fake.port}
            self.fakes[sensor.name], self._updates[sensor.name] = fake, {**update, "rate_hz": rate}

    def _finger_pose(self, finger: str):
        gripper = self.cell.config.gripper
        return lambda: self.cell.T_world_gripper() @ T_gripper_finger(gripper, finger, self.robotiq.width_m)

    def config(self) -> CellConfig:
        """The cell config with the gripper and every tactile sensor pointing at its fake."""
        c = self.cell.config
        tactile = [s.model_copy(update=self._updates[s.name]) for s in c.tactile]
        gripper = c.gripper.model_copy(update={"port": self.robotiq.port})
        return c.model_copy(update={"tactile": tactile, "gripper": gripper})

    def __enter__(self):
        self.robotiq.start()
        for fake in self.fakes.values():
            fake.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        for fake in self.fakes.values():
            fake.__exit__(*exc)
        self.robotiq.stop()
