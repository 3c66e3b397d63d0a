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

With ``world_jaws`` (the supervisor's simulated cell) the fakes are fronts for the cell's
own simulated devices: the fake Robotiq hands each goal to the cell's ``SimGripper`` (so a
grasp through the real driver squeezes, holds and carries in the world), and each tactile
fake streams the forces of the cell's own ``SimTactileSensor`` of that name (the same pad
model, friction and saturation as the in-process cell). ``world_lock`` is held around every
change the jaws make to the world.
"""

import threading


from config.hand_geometry import T_gripper_finger
from config.schema import CellConfig
from sim_fakes.gripper import FakeRobotiq, world_touch_probe
from sim_fakes.tactile import FakeContactile, FakeXelaServer, FakeXelaSlcan
from sim_fakes.world import SimTactileSensor


def _cached_forces(finger: SimTactileSensor, world):
    """``finger.contact_forces`` computed again only when the finger or an object moved: a fake
    streams 100 frames a second, mostly of a finger at rest, and each world query costs ms."""
    cache = {"key": None, "forces": None}

    def forces():
        key = (world.version, finger.finger_pose().tobytes())
        if key != cache["key"]:
            cache["forces"], cache["key"] = finger.contact_forces(), key
        return cache["forces"]

    return forces


class ProtocolCell:
    """Fakes wired to a ``SimCell`` (anything with config, world, clock and T_world_gripper())."""

    def __init__(self, cell, *, xela_transport: str = "can", time_scale: float = 1.0, max_rate_hz: int = 100,
                 seed: int = 0, world_jaws: bool = False, world_lock=None):
        self.cell = cell
        c: CellConfig = cell.config
        self.world_lock = world_lock or threading.Lock()
        if world_jaws:
            self.robotiq = FakeRobotiq(c.gripper, jaws=cell.gripper, world_lock=self.world_lock, time_scale=time_scale)
        else:
            self.robotiq = FakeRobotiq(c.gripper, time_scale=time_scale,
                                       touching=world_touch_probe(cell.world, cell.T_world_gripper, c.gripper))
        self.fingers, self.fakes, self._updates = {}, {}, {}
        sim = c.simulation
        own = {s.name: s for s in cell.tactile} if world_jaws else {}
        for k, sensor in enumerate(c.tactile):
            finger = own.get(sensor.name) or SimTactileSensor(
                sensor, c.gripper.finger, cell.world, self._finger_pose(sensor.finger), cell.clock,
                stiffness_n_per_m=sim.taxel_stiffness_n_per_m, noise_n=0.0, seed=seed + k)
            self.fingers[sensor.name] = finger
            source = _cached_forces(finger, cell.world)
            rate = min(int(sensor.rate_hz), max_rate_hz)
            sensor = sensor.model_copy(update={"rate_hz": rate})
            if sensor.kind == "contactile":
                fake = FakeContactile(sensor, source, seed=seed + k)
                update = {"transport": "serial", "port": fake.port}
            elif xela_transport == "websocket":
                fake = FakeXelaServer(sensor, source, seed=seed + k)
                update = {"transport": "websocket", "websocket_url": fake.url}
            else:
                # the supervisor's cell does not pace CAN frames on the wire: a 2 kHz fake thread in its
                # process would take the interpreter from the drivers it serves
                fake = FakeXelaSlcan(sensor, source, seed=seed + k, wire_paced=not world_jaws)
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
