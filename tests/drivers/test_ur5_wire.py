"""The fake controller's pieces without sockets: RTDE codec, script handshake, dashboard,
and the driver's code tables."""

import struct

import numpy as np
import pytest

from drivers.interfaces import SafetyState
from drivers.ur5 import SafetyMode, safety_state_of
from planning.kinematics import load_ur5
from sim_fakes.ur5 import DONE, READY, Cmd, ControlScript, MotionFault, Registers, UR5Motion, answer
from sim_fakes.ur5 import rtde_wire as wire
from sim_fakes.ur5.state import PROTECTIVE_STOP, UR5_HOME, FakeURController, _register_offset


def test_recipe_packs_and_unpacks_in_order():
    names = ["timestamp", "actual_q", "robot_mode", "joint_mode", "output_int_register_0"]
    types = [wire.variable_type(n, inputs=False) for n in names]
    assert types == ["DOUBLE", "VECTOR6D", "INT32", "VECTOR6INT32", "INT32"]
    recipe = wire.Recipe(1, names, types)
    values = [1.5, (0.1, 0.2, 0.3, 0.4, 0.5, 0.6), 7, (253,) * 6, 2]
    payload = recipe.pack(values)
    assert payload[0] == 1 and len(payload) == 1 + 8 + 48 + 4 + 24 + 4
    back = recipe.unpack(payload[1:])
    assert back["actual_q"] == values[1] and back["output_int_register_0"] == 2


def test_deframer_splits_packages_across_reads():
    stream = wire.frame(wire.Package.START, b"\x01") + wire.frame(wire.Package.DATA_PACKAGE, b"\x02abc")
    d = wire.Deframer()
    assert d.feed(stream[:2]) == []
    got = d.feed(stream[2:7]) + d.feed(stream[7:])
    assert got == [(wire.Package.START, b"\x01"), (wire.Package.DATA_PACKAGE, b"\x02abc")]


def test_unknown_names_answer_not_found():
    assert wire.variable_type("input_double_register_47", inputs=True) == "DOUBLE"
    assert wire.variable_type("output_int_register_2", inputs=True) is None  # outputs are not writable
    assert wire.variable_type("input_bit_register_10", inputs=True) is None  # bits 0-63 are the bulk words
    reply = wire.setup_reply(3, ["INT32", None], inputs=True)
    size, ptype = struct.unpack(">HB", reply[:3])
    assert ptype == wire.Package.SETUP_INPUTS and reply[3] == 3 and reply[4:] == b"INT32,NOT_FOUND"


def _script():
    motion = UR5Motion(load_ur5(), UR5_HOME, 0.002)
    events = []
    regs = Registers()
    script = ControlScript(regs, motion, lambda why: events.append(("fault", why)),
                           lambda why: events.append(("end", why)))
    return regs, motion, script, events


def _run(script, motion, ticks, now=0):
    for k in range(ticks):
        script.kick(now + k)
        script.tick(now + k)
        motion.step()
        script.after_motion()


def test_waiting_command_answers_done_then_ready_after_no_cmd():
    regs, motion, script, _ = _script()
    assert regs.out_int[0] == READY
    target = np.array(UR5_HOME) + 0.05
    regs.in_int[0], regs.in_int[1] = Cmd.MOVEJ, 0
    regs.in_double[:8] = [*target, 1.0, 2.0]
    _run(script, motion, 1)
    assert regs.out_int[0] == READY  # still moving: a synchronous movej answers when it is done
    _run(script, motion, 400)
    assert regs.out_int[0] == DONE and np.allclose(motion.q, target)
    _run(script, motion, 5)
    assert script.commands_seen[Cmd.MOVEJ] == 1  # the id stays in the register: run once only
    regs.in_int[0] = Cmd.NO_CMD
    _run(script, motion, 1)
    assert regs.out_int[0] == READY


def test_servoj_is_realtime_and_async_moves_report_progress():
    regs, motion, script, _ = _script()
    regs.in_int[0] = Cmd.SERVOJ
    regs.in_double[:11] = [*(np.array(UR5_HOME) + 0.01), 0, 0, 0.002, 0.05, 300]
    _run(script, motion, 3)
    assert regs.out_int[0] == READY and motion.mode == "servo" and script.commands_seen[Cmd.SERVOJ] == 3
    regs.in_int[0], regs.in_int[1] = Cmd.MOVEJ, 1
    regs.in_double[:8] = [*UR5_HOME, 1.0, 2.0]
    _run(script, motion, 1)
    assert regs.out_int[0] == DONE and regs.out_int[2] & 0x8000  # started: running bit set
    regs.in_int[0] = Cmd.NO_CMD
    _run(script, motion, 300)
    assert not regs.out_int[2] & 0x8000 and np.allclose(motion.q, UR5_HOME)


def test_watchdog_stops_the_program_when_inputs_stop():
    regs, motion, script, events = _script()
    regs.in_int[0], regs.in_double[0] = Cmd.SET_WATCHDOG, 20.0
    script.tick(0)
    assert script.watchdog_hz == 20.0
    script.tick(script.last_input_ns + int(0.06e9))
    assert events and events[0][0] == "end" and "watchdog" in events[0][1]


def test_servo_jump_is_a_motion_fault():
    motion = UR5Motion(load_ur5(), UR5_HOME, 0.002)
    with pytest.raises(MotionFault, match="rad from the arm"):
        motion.servoj(np.array(UR5_HOME) + 1.0, lookahead_time=0.05)


def test_dashboard_refuses_early_unlock_then_releases():
    c = FakeURController(pstop_unlock_delay_s=0.0)
    assert answer(c, "PolyscopeVersion").startswith("URSoftware 5.11.1.108318")
    c.protective_stop("test")
    assert c.safety_mode == PROTECTIVE_STOP
    c.pstop_unlock_delay_s = 60.0
    assert answer(c, "unlock protective stop").startswith("Cannot unlock")
    c.pstop_unlock_delay_s = 0.0
    assert answer(c, "unlock protective stop") == "Protective stop releasing"
    assert answer(c, "safetymode") == "Safetymode: NORMAL"


def test_register_offset_is_read_from_the_uploaded_script():
    assert _register_offset("    global reg_offset_int = 24\n") == 24
    assert _register_offset("def x():\nend\n") == 0


@pytest.mark.parametrize("mode, state", [(SafetyMode.NORMAL, SafetyState.NORMAL),
                                         (SafetyMode.PROTECTIVE_STOP, SafetyState.PROTECTIVE_STOP),
                                         (SafetyMode.ROBOT_EMERGENCY_STOP, SafetyState.EMERGENCY_STOP),
                                         (SafetyMode.SAFEGUARD_STOP, SafetyState.SAFEGUARD_STOP),
                                         (42, SafetyState.FAULT)])
def test_safety_modes_map_to_cell_states(mode, state):
    assert safety_state_of(int(mode)) is state
