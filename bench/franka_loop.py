"""``cell bench franka_loop``: the libfranka backend's 1 kHz control loop against the
pylibfranka stand-in, with the bridge's publisher and command threads busy.

The whole bridge runs in this process (``PandaBridge`` + ``LibfrankaBackend`` handed the
stand-in module), publishing state at ``--state-hz`` over Zenoh on loopback, while a
supervisor-side session streams servo setpoints at ``--servo-hz`` (a slow sine on every
joint) and asks for the state with a get every 2 ms. The stand-in records, per control
cycle, the period between the robot's ticks served and the host's compute time
(readOnce -> writeOnce). ``--baseline`` first runs the bare loop on the same stand-in
(readOnce, hold the position, writeOnce; nothing else in the process), so the run
reports the ratio. Figures: period error |period - 1 ms| p50/p99/p99.9/max, compute time
p50/p99/max, late cycles (period > 1.5 ms) and lost setpoints (writeOnce after the next tick).
"""

import argparse
import json
import math
import multiprocessing
import os
import sys
import threading
import time

import numpy as np
import zenoh

from config.loader import load_config, shipped_path
from drivers.panda import BridgeOptions, LibfrankaBackend, PandaBridge, encode_servo, key
from drivers.zenoh_config import peer_config
from planning.kinematics import load_panda
from planning.trajectories import MotionLimits
from sim_fakes.panda import pylibfranka_standin as standin
from sim_fakes.panda.bridge_process import free_tcp_endpoint

LATE_S = 0.0015


def summary(cycles: list[tuple[float, float]]) -> dict:
    """Period error and compute time statistics (ms) of recorded (period, compute) cycles."""
    a = np.array(cycles[1:], float)  # the first cycle has no period
    if len(a) == 0:
        raise ValueError("no control cycles were recorded")
    err, compute = np.abs(a[:, 0] - standin.PERIOD_S) * 1e3, a[:, 1] * 1e3
    return {"cycles": int(len(a)), "period_error_ms": {q: float(np.percentile(err, p)) for q, p in
                                                       (("p50", 50), ("p99", 99), ("p99.9", 99.9))}
            | {"max": float(err.max())},
            "compute_ms": {"p50": float(np.percentile(compute, 50)), "p99": float(np.percentile(compute, 99)),
                           "max": float(compute.max())},
            "late_cycles": int((a[:, 0] > LATE_S).sum()),
            "lost_setpoints": int((a[:, 1] > standin.PERIOD_S).sum())}


def bare_loop(seconds: float) -> dict:
    """The baseline: the stand-in's control session driven by the thinnest possible loop."""
    robot = standin.Robot("172.16.0.2", standin.RealtimeConfig.kIgnore)
    ctrl = robot.start_joint_position_control(standin.ControllerMode.JointImpedance)
    end = time.monotonic() + seconds
    while True:
        state, _ = ctrl.readOnce()
        command = standin.JointPositions(state.q)
        command.motion_finished = time.monotonic() >= end
        ctrl.writeOnce(command)
        if command.motion_finished:
            return summary(robot.cycles)


def bridge_loop(seconds: float, state_hz: float, servo_hz: float) -> dict:
    config = load_config(shipped_path("sim"))
    lim = config.panda.joint_limits
    model = load_panda(q_min=lim.q_min, q_max=lim.q_max, dq_max=lim.dq_max)
    limits = MotionLimits(lim.dq_max, lim.ddq_max, lim.dddq_max, lim.q_min, lim.q_max, model.joint_names)
    backend = LibfrankaBackend("172.16.0.2", limits, servo_timeout_s=0.2, realtime=False, use_gripper=False,
                               module=standin)
    endpoint, prefix = free_tcp_endpoint(), "bench/franka"
    bridge = PandaBridge(backend, model, BridgeOptions(endpoint, key_prefix=prefix, state_rate_hz=state_hz))
    stop = threading.Event()
    server = threading.Thread(target=bridge.run, args=(stop,), name="bridge", daemon=True)
    server.start()
    deadline = time.monotonic() + 10.0
    while bridge.counters["published"] == 0:  # a get before the first state has no answer
        if time.monotonic() > deadline:
            raise TimeoutError("the bridge did not start within 10 s")
        time.sleep(0.01)
    robot = backend.robot  # kept: close() lets go of it
    # the supervisor side runs in its own process, as on the cell: only the bridge's threads share this one
    ctx = multiprocessing.get_context("spawn")
    counts = ctx.Queue()
    client = ctx.Process(target=_supervisor_side, args=(endpoint, prefix, seconds, servo_hz, counts))
    client.start()
    seq, gets = counts.get(timeout=seconds + 30.0)
    client.join(5.0)
    phase = backend.motion.phase
    stop.set()
    server.join(5.0)
    result = summary(robot.cycles)
    result.update(servo_setpoints=seq, state_gets=gets, published=bridge.counters["published"],
                  servo_received=bridge.counters["servo"], motion_phase_at_end=phase)
    return result


def _supervisor_side(endpoint: str, prefix: str, seconds: float, servo_hz: float, counts) -> None:
    """Stream servo setpoints (a slow sine) and get the state every other setpoint."""
    with zenoh.open(peer_config(connect=[endpoint])) as session:
        servo = session.declare_publisher(key(prefix, "servo"))
        q0, t0 = np.array(standin.Q_START), time.monotonic()
        next_t, seq, gets = t0, 0, 0
        while time.monotonic() - t0 < seconds:
            now = time.monotonic()
            if now >= next_t:
                seq += 1
                servo.put(encode_servo(seq, q0 + 0.1 * math.sin(2 * math.pi * 0.5 * (now - t0))))
                next_t += 1.0 / servo_hz
                if seq % 2 == 0:
                    session.get(key(prefix, "state"), timeout=0.5).recv()
                    gets += 1
            time.sleep(max(0.0, min(next_t - time.monotonic(), 0.002)))
    counts.put((seq, gets))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="cell bench franka_loop", description=__doc__.split("\n\n")[0])
    p.add_argument("--seconds", type=float, default=10.0)
    p.add_argument("--state-hz", type=float, default=1000.0)
    p.add_argument("--servo-hz", type=float, default=500.0)
    p.add_argument("--baseline", action="store_true", help="run the bare loop first and report the ratio")
    p.add_argument("--switch-interval-s", type=float, default=None,
                   help="sys.setswitchinterval for the bridge process (CPython default 0.005 s)")
    p.add_argument("--seed", type=int, default=0, help="unused (the run is deterministic in its inputs)")
    p.add_argument("--json", default=None, help="also write the result to this file")
    args = p.parse_args(argv)
    if args.switch_interval_s is not None:
        sys.setswitchinterval(args.switch_interval_s)
    out = {"load_average": os.getloadavg(), "switch_interval_s": sys.getswitchinterval()}
    if args.baseline:
        out["bare"] = bare_loop(args.seconds)
    out["bridge"] = bridge_loop(args.seconds, args.state_hz, args.servo_hz)
    if args.baseline:
        bare, full = out["bare"]["period_error_ms"]["p99"], out["bridge"]["period_error_ms"]["p99"]
        out["p99_period_error_ratio"] = full / bare if bare > 0 else math.inf
    out["load_average_after"] = os.getloadavg()
    text = json.dumps(out, indent=2)
    print(text)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
