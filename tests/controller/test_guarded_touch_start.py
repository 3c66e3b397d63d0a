"""A guarded touch starts from where the arm was sent, whatever kinematic error its reported pose carries."""

import numpy as np

from controller import assembly
from controller.touch import guarded_touch
from sim_fakes.world import SimCell


def test_a_touch_from_the_pose_the_arm_was_sent_to_is_not_refused_for_its_reported_pose_error(sim_config):
    cfg = sim_config.model_copy(deep=True)
    cfg.simulation.kinematic_noise.position_m = 0.003  # a reported pose 3 mm (sigma) off the arm's FK
    cell = SimCell(cfg)
    with cell:
        ur5, _ = assembly.sim_arms(cell)
        xela = next(s for s in cell.tactile if s.name == "xela")
        xela.start()
        T_start = ur5.model.fk(ur5.joint_state().q)  # the pose the arm was sent to, in its base frame
        reported_off = np.linalg.norm(ur5.tool_pose().T_base_tool[:3, 3] - T_start[:3, 3])
        assert reported_off > 1e-3  # the case: the reported pose is further off than the start check allows
        result = guarded_touch(ur5, [xela], T_start, [0.0, 0.0, 1.0], max_travel_m=0.01, speed_m_s=0.03,
                               tau_f=1.1, max_force_n=15.0, max_sample_age_s=0.5)
        assert not result.contacted and result.travel_m > 0.009  # upwards into free air: it ran its line
