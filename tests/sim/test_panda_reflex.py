"""The Panda bridge's sim backend with the world attached: a move into the table ends in a
cartesian reflex, as the real arm stops above its collision thresholds."""

import numpy as np

from core.transforms import look_at
from drivers.panda import JointMotionGenerator, error_mask
from planning.trajectories import MotionLimits
from sim_fakes.panda.sim_backend import SimPandaBackend
from sim_fakes.world import true_geometry


def test_a_move_into_the_table_ends_in_a_cartesian_reflex(sim_config):
    lim = sim_config.panda.joint_limits
    limits = MotionLimits(np.asarray(lim.dq_max) * 0.5, np.asarray(lim.ddq_max) * 0.5, np.asarray(lim.dddq_max),
                          np.asarray(lim.q_min), np.asarray(lim.q_max))
    backend = SimPandaBackend(sim_config, limits, servo_timeout_s=0.5, seed=2, world=True)
    backend.arm.connect()
    backend.motion = JointMotionGenerator(
        limits, backend.arm.joint_state().q, dt=backend.dt, servo_timeout_s=0.5)
    truth = true_geometry(sim_config, 2)
    T_cam = look_at([0.25, 0.35, -0.05], [0.25, 0.35, -1.0], up=(0.0, 1.0, 0.0))  # 5 cm below the table top
    flange = np.linalg.inv(truth.T_world_panda_base) @ T_cam @ np.linalg.inv(truth.T_flange_camera)
    target = backend.arm.model.ik(flange, q_seed=backend.arm.joint_state().q).q
    backend.motion.start_move(target, 0.5, 30.0)
    for _ in range(20000):
        backend._tick()  # the control thread's tick, stepped here without real time
        if backend.motion_blocker():
            break
    assert backend.motion_blocker() == "the arm is in reflex (errors present); send recover"
    state = backend.state()
    assert state.errors & error_mask(("cartesian_reflex",))
    assert np.linalg.norm(state.wrench_ext[:3]) > sim_config.simulation.contact.panda_collision_force_n
