"""The world mirror of the protocol-stack cell: copies only moving arms into the world, sends the
contact force back to the arm's controller, and counts robot time at the time scale (the
driver-paced streams of guarded touches at real time)."""

import threading

import numpy as np

from controller.assembly.mirror import ArmMirror, MirrorLink
from sim_fakes.world import SimClock


class Source:
    connected = True

    def __init__(self):
        self.q = np.zeros(6)

    def joint_state(self):
        return type("J", (), {"q": self.q.copy()})


class Target:
    def __init__(self):
        self.copies = []

    def mirror_to(self, q):
        self.copies.append(q.copy())

    def contact_force_base(self):
        return np.array([0.0, 0.0, 7.0])


def _mirror(paced=lambda: False, scale=4.0):
    source, target, forces, clock = Source(), Target(), [], SimClock()
    mirror = ArmMirror([MirrorLink(source, target, on_force=forces.append, paced_in_wall_time=paced)], clock,
                       world_lock=threading.Lock(), time_scale=scale)
    return mirror, source, target, forces, clock


def test_an_arm_at_rest_is_copied_once_and_adds_no_robot_time(monkeypatch):
    mirror, source, target, forces, clock = _mirror()
    times = iter([0.0, 0.01, 0.02, 0.03])
    monkeypatch.setattr("controller.assembly.mirror.time.monotonic", lambda: next(times))
    for _ in range(4):
        mirror.step()
    assert len(target.copies) == 1 and len(forces) == 1 and clock.now_ns() == 0


def test_a_moving_arm_counts_robot_time_at_the_scale_and_sends_its_force(monkeypatch):
    mirror, source, target, forces, clock = _mirror(scale=4.0)
    times = iter([0.0, 0.01, 0.02])
    monkeypatch.setattr("controller.assembly.mirror.time.monotonic", lambda: next(times))
    mirror.step()
    source.q[0] = 0.01
    mirror.step()
    source.q[0] = 0.02
    mirror.step()
    assert len(target.copies) == 3 and np.allclose(forces[-1], [0, 0, 7.0])
    assert abs(clock.now_ns() / 1e9 - 2 * 0.01 * 4.0) < 1e-9


def test_a_stream_the_driver_paces_counts_at_real_time(monkeypatch):
    mirror, source, target, forces, clock = _mirror(paced=lambda: True, scale=4.0)
    times = iter([0.0, 0.01])
    monkeypatch.setattr("controller.assembly.mirror.time.monotonic", lambda: next(times))
    mirror.step()
    source.q[0] = 0.01
    mirror.step()
    assert abs(clock.now_ns() / 1e9 - 0.01) < 1e-9
