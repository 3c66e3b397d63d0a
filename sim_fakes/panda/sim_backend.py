"""The Panda bridge's sim backend: a simulated Panda (and, optionally, its camera)
advancing in real time, plugged into the bridge core by ``cell bridge panda --backend sim``.

A control thread ticks every ``1 / control_hz`` s on absolute deadlines: it steps the
bridge's motion generator and streams the setpoint into a ``SimArm`` (which refuses
joint-limit and speed violations as the real arm would), so simulated time follows
the wall clock. Faults can be injected (reflex, user stop) to exercise recovery.

The camera (``camera=True``) is built on the first capture: the world, its meshes and
open3d cost seconds, which a bridge that only moves should not pay.
"""

import threading
import time

import numpy as np

from config.schema import CellConfig
from core.errors import DeviceError, SafetyStop
from drivers.panda import (
    MODE_CODES,
    JointMotionGenerator,
    PandaBackend,
    PandaState,
    Unsupported,
    encode_capture,
    error_mask,
)
from planning.kinematics import load_panda
from planning.trajectories import MotionLimits
from sim_fakes.panda.franka_hand import SimFrankaHand
from sim_fakes.world import PANDA_HOME, SimArm, SimClock

CATCH_UP_TICKS = 10  # after a stall longer than this many periods, resync instead of bursting
FAULTS = {
    "reflex": ("reflex", ("cartesian_reflex",)),
    "user_stop": ("user_stopped", ()),
}


class SimPandaBackend(PandaBackend):
    """The simulated Panda at ``PANDA_HOME``; poses in its base frame (panda_link0)."""

    name = "sim"

    def __init__(self, config: CellConfig, limits: MotionLimits, *, servo_timeout_s: float,
                 control_hz: float = 500.0, camera: bool = False, seed: int | None = None, world: bool = False,
                 time_scale: float = 1.0, q0=None):
        """``time_scale``: simulated robot seconds per wall second (the control thread still ticks
        at ``control_hz`` of wall time, each tick advancing the arm ``time_scale / control_hz`` s)."""
        super().__init__(limits, servo_timeout_s=servo_timeout_s)
        if not 0 < time_scale <= 50:
            raise ValueError(f"time_scale={time_scale}: give a factor in (0, 50]")
        self.config, self.wall_dt, self.camera_enabled = config, 1.0 / control_hz, camera
        self.dt = self.wall_dt * time_scale  # simulated seconds per tick
        self.q0 = np.array(PANDA_HOME if q0 is None else q0, float)  # a restarted bridge: where the arm stopped
        self.seed = config.simulation.seed if seed is None else seed
        lim = config.panda.joint_limits
        self._fk_model = load_panda(q_min=lim.q_min, q_max=lim.q_max, dq_max=lim.dq_max)
        self._fk_lock = threading.Lock()
        self.clock = SimClock(time.monotonic_ns())
        self.arm = SimArm("sim_panda", load_panda(), lim, self.clock, self.q0, servo_dt_s=self.dt)
        self.hand = SimFrankaHand()
        self._mode_fault: str | None = None  # None, "reflex" or "user_stopped"
        self._errors = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._camera = None
        self._camera_lock = threading.Lock()
        self._wrench = np.zeros(6)
        if world:  # links and camera body checked against the simulated world: a reflex on contact
            self._attach_world()

    def _attach_world(self) -> None:
        from sim_fakes.world import generate_scene, link_bodies, true_geometry
        from sim_fakes.world.bodies import camera_body
        from sim_fakes.world.contact import ArmContact

        cfg = self.config
        truth = true_geometry(cfg, self.seed)
        self._world = generate_scene(cfg.simulation, cfg.geometry.table, self.seed)
        body = [camera_body(truth.T_flange_camera)]
        contact = ArmContact(self._world, self.arm.model, truth.T_world_panda_base,
                             link_bodies("panda.urdf", "panda_link0"), lambda: body, cfg.simulation.contact)
        c = cfg.simulation.contact
        self.arm.attach_contact(contact, c.panda_collision_force_n, "collision reflex", c.check_step_rad)

    # -- lifecycle --------------------------------------------------------------------
    def start(self) -> None:
        self.arm.connect()
        self.motion = JointMotionGenerator(self.limits, self.q0, dt=self.dt, servo_timeout_s=self.servo_timeout_s)
        self._thread = threading.Thread(target=self._loop, name="sim-panda-control", daemon=True)
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
        self.arm.close()

    # -- control loop -------------------------------------------------------------------
    def _loop(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            next_t += self.wall_dt
            late = time.monotonic() - next_t
            if late > CATCH_UP_TICKS * self.wall_dt:
                next_t = time.monotonic()  # a long stall: the simulated arm pauses with it
            self._tick()
            self._stop.wait(max(0.0, next_t - time.monotonic()))

    def _tick(self) -> None:
        q, _ = self.motion.tick(self.dt)
        if self.arm.safety_state().can_move:
            try:
                self.arm.servo_joints(q)
            except SafetyStop as exc:
                if self.arm.stop_reason:  # contact above the collision thresholds
                    self._fault("reflex", ("cartesian_reflex",), str(exc))
                else:  # the generator should never do this: treat it as a reflex
                    self._fault("reflex", ("joint_motion_generator_velocity_limits_violation",), str(exc))
            force = self.arm.contact_force_base()
            self._wrench = np.concatenate([force, np.zeros(3)])
        else:
            self.clock.advance(self.dt)
        self.hand.tick(self.dt)

    # -- state ----------------------------------------------------------------------------
    def state(self) -> PandaState:
        # The simulated arm sits exactly on the generator's setpoint (the SimArm only checks
        # it), so the state is read from the generator: q, dq and phase of one instant.
        q, dq, phase = self.motion.snapshot()
        with self._fk_lock:
            T = self._fk_model.fk(q)
        return PandaState(seq=0, t_ns=time.monotonic_ns(), q=q, dq=dq, T_base_flange=T, wrench_ext=self._wrench.copy(),
                          tau_ext=np.zeros(7), gripper_width_m=self.hand.width_m,
                          gripper_grasped=self.hand.grasped, mode=MODE_CODES[self._mode_name()],
                          motion=phase, errors=self._errors)

    def _mode_name(self) -> str:
        if self._mode_fault:
            return self._mode_fault
        return "idle" if self.motion.phase == "idle" else "move"

    def motion_blocker(self) -> str | None:
        if self._mode_fault == "reflex":
            return "the arm is in reflex (errors present); send recover"
        if self._mode_fault == "user_stopped":
            return "the user stop is pressed; release it, then recover"
        return None

    def recover(self, timeout_s: float) -> None:
        if self._mode_fault == "user_stopped":
            raise DeviceError("cannot recover while the user stop is pressed; release it first")
        self.arm.recover()
        self._mode_fault, self._errors = None, 0
        self.motion.release(self.arm.joint_state().q)

    # -- gripper, camera, faults ---------------------------------------------------------
    def gripper(self, request: dict) -> dict:
        return self.hand.command(**request)

    def capture(self, timeout_s: float) -> bytes:
        if not self.camera_enabled:
            raise Unsupported("this sim bridge runs without a camera; start it with --camera")
        with self._camera_lock:
            camera = self._camera or self._build_camera()
            T_base_flange = self.state().T_base_flange
            frame = camera.capture(timeout_s=timeout_s)
        return encode_capture(frame.t_ns, frame.colour, frame.depth, frame.depth_scale, T_base_flange)

    def _build_camera(self):
        from sim_fakes.world import (
            SimCamera,  # open3d: seconds to import, so only on demand
            generate_scene,
        )

        cfg = self.config
        world = generate_scene(cfg.simulation, cfg.geometry.table, self.seed)
        T_world_base = cfg.geometry.T_world_panda_base.matrix()
        T_flange_camera = cfg.panda.T_flange_camera.matrix()
        pose = lambda: T_world_base @ self.state().T_base_flange @ T_flange_camera  # noqa: E731
        self._camera = SimCamera(cfg.camera, world, pose, cfg.simulation.depth_noise, self.clock, seed=self.seed)
        self._camera.connect()
        return self._camera

    def inject_fault(self, fault: str) -> dict:
        if fault == "release_user_stop":
            if self._mode_fault == "user_stopped":
                self._mode_fault = "reflex"  # as on the robot: released, but errors to acknowledge
            return {"mode": self._mode_name()}
        if fault not in FAULTS:
            raise ValueError(f"unknown fault {fault!r}; known: {sorted(FAULTS) + ['release_user_stop']}")
        mode, errors = FAULTS[fault]
        self._fault(mode, errors, f"injected {fault}")
        return {"mode": self._mode_name()}

    def _fault(self, mode: str, errors: tuple[str, ...], message: str) -> None:
        self.arm.trigger_protective_stop()
        self._mode_fault, self._errors = mode, error_mask(errors)
        self.motion.halt(f"{mode}: {message}", self.arm.joint_state().q)
