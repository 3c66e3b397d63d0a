"""Share the fake controller's UR5 joints with the simulated world, so that simulated
fingers feel what the RTDE-driven arm touches.

The fake controller and the world live in different processes; whoever reads the
controller's state (the driver's loop) mirrors ``q`` into the ``SimCell``'s UR5
through its public ``Arm`` calls, then reads the simulated tactile sensors. Both use
``load_ur5()`` and the same base frame, so poses agree to float precision.
"""

import numpy as np

from core.errors import SafetyStop

from sim_fakes.world import SimArm, SimCell


def mirror_joints(arm: SimArm, q) -> None:
    """Put the simulated arm at ``q`` (rad): a servo step when it is one, else a move."""
    q = np.asarray(q, float)
    step = np.abs(q - arm.joint_state().q)
    try:
        if np.all(step <= np.asarray(arm.limits.dq_max) * arm.servo_dt_s):
            arm.servo_joints(q)
        else:
            arm.move_joints(q, speed_scale=1.0, timeout_s=1e9)  # simulated time: any duration is fine
    except SafetyStop:
        # A mirror follows an arm that moves elsewhere: the hard contact is judged there (the fake
        # controller's own contact check), so the mirror stays where the step put it and goes on.
        arm.recover()


class TactileContact:
    """A guarded-move predicate: mirror the state's joints, then contact when any taxel of
    ``sensor_names`` (default all) reaches ``tau_f`` (default: each sensor's own).

    ``last_frames`` keeps the frames that decided, for inspection; ``evaluations`` counts calls.
    """

    def __init__(self, cell: SimCell, sensor_names: list[str] | None = None, tau_f: float | None = None):
        self.cell = cell
        chosen = sensor_names or [s.name for s in cell.tactile]
        self.sensors = [s for s in cell.tactile if s.name in chosen]
        if len(self.sensors) != len(chosen):
            raise ValueError(f"unknown tactile sensors in {chosen}; the cell has {[s.name for s in cell.tactile]}")
        self.tau = {s.name: tau_f or s.config.tau_f for s in self.sensors}
        self.last_frames: dict = {}
        self.evaluations = 0

    def __call__(self, state) -> bool:
        mirror_joints(self.cell.ur5, state.q)
        self.evaluations += 1
        self.last_frames = {s.name: s.latest() for s in self.sensors}
        return any(float(f.normalised.max()) >= self.tau[name] for name, f in self.last_frames.items())


def world_contact(cell: SimCell):
    """``contact(q)`` for the fake controller: the simulated cell's UR5 bodies against its world at
    ``q``, as the force on the arm in its base frame (N); pushes move the world's objects."""
    R_base_world = cell.truth.T_world_ur5_base[:3, :3].T

    def contact(q) -> np.ndarray:
        return R_base_world @ cell.ur5.mirror_to(q).force_world

    return contact
