"""The safety envelope's kinematics are the configured UR model's (issue 12: the simulated arm is a UR5e)."""

import numpy as np

from config.loader import load_config, shipped_path
from config.safety_limits import ur5_safety_limits
from planning.envelope import Envelope
from planning.kinematics import load_ur5


def test_the_envelope_of_a_ur5e_moves_like_a_ur5e():
    config = load_config(shipped_path("sim"))
    assert config.ur5.model == "ur5e"
    envelope = Envelope(ur5_safety_limits(config))
    q = np.array([0.3, -1.2, 1.4, -1.8, -1.5, 0.2])
    ur5e, ur5 = load_ur5(model="ur5e").fk(q), load_ur5(model="ur5").fk(q)
    assert np.linalg.norm(ur5e[:3, 3] - ur5[:3, 3]) > 0.01  # the two models do differ at q
    assert np.allclose(envelope.model.fk(q), ur5e, atol=1e-9)
