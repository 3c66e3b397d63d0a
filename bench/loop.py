"""`cell bench loop --json FILE [--seconds S] [--hz 500]`: the UR5 control loop, measured.

The real ur_rtde client streams servoJ to the fake controller process (its own
loopback address) through the safety envelope (the arm comes from the cell assembly and
every setpoint passes ``SafeArm.servo_stream()``'s check: joints, step speed, tool points
in the workspace box, the body against the table and itself), with Ruckig online and a
tactile predicate in every cycle: back-to-back
guarded touches of the XELA fingertip on the simulated table, the fingertip sampled by
a tactile feed process at the sensor's rate. controller.rt's loop paces the cycles.

Reported (JSON ``summary``): period-error p50/p99/p99.9/max and missed deadlines, the
step's own CPU time per cycle (p50/p99/max) and wall time (p99/max), what caused the misses
(late wake-up or long step) and the worst second's count, the misses of a bare loop (a step
that does nothing, same thread, CPU and priority) run just before and just after, whether
SCHED_FIFO was on, the worst guarded stop (cycles from the contact sample's arrival to
the cycle that sent the hold), the envelope check's cost per cycle (p50/p99/max ms), and the Zenoh state round trip to the Panda bridge from
``bench/zenoh_rtt.py`` (null when that module is absent). ``--rt both`` runs without and
then with real-time scheduling; ``summary`` is the last run, ``runs`` has each.
"""

import os

# Single-threaded BLAS before numpy loads anywhere in this process (see controller/rt_setup.py).
for _name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_name] = "1"

import argparse  # noqa: E402
import importlib  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

SUMMARY_KEYS = ("cycles", "period_error_p50_ms", "period_error_p99_ms", "period_error_p999_ms",
                "period_error_max_ms", "missed_deadlines", "step_cpu_p50_ms", "step_cpu_p99_ms", "step_cpu_max_ms",
                "step_time_p99_ms", "step_time_max_ms", "miss_causes", "worst_second_misses",
                "bare_missed_before", "bare_missed_after", "rt_scheduling", "guarded_stop_cycles_max",
                "envelope_check_p50_ms", "envelope_check_p99_ms", "envelope_check_max_ms",
                "zenoh_rtt_p50_ms", "zenoh_rtt_p99_ms")
START_CLEARANCE_M = 0.010  # the fingertip starts this far above the table
TRAVEL_M = 0.014  # guarded travel per touch: contact after ~10 mm; never past the workspace floor (5 mm under the table)
# Ruckig's home/retract moves at this fraction of the joint limits: at full joint speed the
# fingertips would move ~0.5 m/s, over the envelope's tool speed limit (0.25 m/s).
RETRACT_SPEED_SCALE = 0.1
RT_PRIORITY = 80  # the loop; ur_rtde's receive threads get one more (see UR5RTDEArm.io_thread_ids)


def _args(argv):
    p = argparse.ArgumentParser(prog="cell bench loop", description=__doc__.split("\n\n")[0])
    p.add_argument("--json", required=True, help="write the result here")
    p.add_argument("--seconds", type=float, default=20.0, help="loop duration per run (20 s = 10,000 cycles)")
    p.add_argument("--hz", type=float, default=500.0)
    p.add_argument("--rt", choices=("on", "off", "both"), default="on", help="SCHED_FIFO + mlockall")
    p.add_argument("--host", default="127.0.0.20", help="loopback address for the fake controller")
    p.add_argument("--speed", type=float, default=0.02, help="guarded approach speed (m/s)")
    p.add_argument("--cpu", type=int, default=None,
                   help="pin the control process to this CPU (default with --rt on: the last one; -1: no pinning)")
    p.add_argument("--isolate", choices=("on", "off"), default="on",
                   help="with a pinned control CPU: move the fake controller, the tactile feed and ur_rtde's "
                        "receive threads to the other CPUs (off: they may share the control CPU)")
    p.add_argument("--gc-freeze", choices=("on", "off"), default="on",
                   help="freeze the start-up heap before the loop (controller.rt_setup.freeze_heap)")
    p.add_argument("--zenoh-samples", type=int, default=2000, help="Zenoh round trips to time (0: skip)")
    return p.parse_args(argv)


def _start_feed(channel_name: str, lifetime_s: float) -> subprocess.Popen:
    """Spawn the feed (it takes seconds to build its SimCell); ``_feed_ready`` waits for it."""
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=str(root))
    return subprocess.Popen([sys.executable, "-m", "sim_fakes.tactile.feed", "--shm", channel_name,
                             "--lifetime-s", str(lifetime_s)], stdout=subprocess.PIPE, cwd=root, env=env)


def _feed_ready(feed: subprocess.Popen) -> None:
    if feed.stdout.closed:
        return
    line = feed.stdout.readline().strip()
    feed.stdout.close()
    if line != b"ready":
        raise RuntimeError(f"the tactile feed process did not start (exit code {feed.poll()})")


def _control_cpu(requested: int | None, mode: str) -> int | None:
    if requested is not None:
        return None if requested < 0 else requested
    return max(os.sched_getaffinity(0)) if mode == "on" else None


def _run(mode: str, args, channel, feed, cfg) -> dict:
    import numpy as np

    from bench._loop_episodes import TouchEpisodes
    from controller import assembly
    from controller.rt import PeriodicLoop
    from controller.rt_setup import (disable_realtime, enable_realtime, freeze_heap, pin_threads,
                                     prioritise_threads, process_thread_ids)
    from drivers.ur5 import plan_line
    from sim_fakes.ur5 import FakeURProcess

    fake = FakeURProcess(args.host, lifetime_s=args.seconds + 120, rt_priority=70 if mode == "on" else 0).start()
    status = enable_realtime(RT_PRIORITY) if mode == "on" else None  # before connecting: threads inherit it
    cpu = _control_cpu(args.cpu, mode)
    if cpu is not None:  # one CPU: no migrations of the loop between a busy and an idle core
        os.sched_setaffinity(0, {cpu})
    arm = assembly.ur5(cfg, host=args.host, rtde_frequency_hz=args.hz, remote_control_check=False)  # SafeArm around the RTDE driver
    try:
        arm.connect()
        io_threads = prioritise_threads(arm.arm.io_thread_ids(), RT_PRIORITY + 1) if status and status.fifo else ""
        _feed_ready(feed)
        others = set(range(os.cpu_count())) - {cpu} if cpu is not None else set()
        isolation = "off"
        if args.isolate == "on" and others:  # the devices' stand-ins and ur_rtde's I/O off the control CPU
            isolation = "; ".join(pin_threads(ids, others) for ids in (
                process_thread_ids(fake.proc.pid), process_thread_ids(feed.pid), arm.arm.io_thread_ids()))
        T = arm.model.fk(arm.joint_state().q)
        T[2, 3] -= _nominal_tip_clearance(cfg, T) - START_CLEARANCE_M  # lower the tool: the fingertip just above
        arm.move_pose(T, speed_scale=0.8)
        frozen = freeze_heap() if args.gc_freeze == "on" else 0
        cycles = int(args.seconds * args.hz)
        load_before = os.getloadavg()
        # the bare loop: same thread, CPU and priority, the same processes and threads around it
        bare_before = PeriodicLoop(args.hz).run(lambda: True, max_cycles=cycles)
        q0 = arm.joint_state().q
        path = plan_line(arm.model, q0, [0.0, 0.0, -1.0], TRAVEL_M)
        stream = arm.servo_stream(speed_scale=RETRACT_SPEED_SCALE)
        episodes = TouchEpisodes(stream, arm.model, path, channel, speed_m_s=args.speed, travel_m=TRAVEL_M,
                                 accel_m_s2=cfg.ur5.guarded_acceleration_m_s2, tau_f=cfg.tactile[0].tau_f,
                                 period_s=1.0 / args.hz)
        stats = PeriodicLoop(args.hz).run(episodes.step, max_cycles=cycles)
        stream.finish()
        bare_after = PeriodicLoop(args.hz).run(lambda: True, max_cycles=cycles)
        load_after = os.getloadavg()
    finally:
        arm.close()
        if status is not None:
            disable_realtime()
        os.sched_setaffinity(0, range(os.cpu_count()))
        fake.stop()
    cost_ms = np.array(stream.cost_samples_ns, float) / 1e6
    p50, p99 = np.percentile(cost_ms, [50, 99]) if cost_ms.size else (float("nan"),) * 2
    summary = dict(stats.summary(), step_cpu_p50_ms=stats.step_cpu_p50_ms, step_cpu_p99_ms=stats.step_cpu_p99_ms,
                   step_cpu_max_ms=stats.step_cpu_max_ms, step_time_p99_ms=stats.step_time_p99_ms,
                   step_time_max_ms=stats.step_time_max_ms, miss_causes=stats.miss_causes,
                   worst_second_misses=stats.worst_second_misses, bare_missed_before=bare_before.missed_deadlines,
                   bare_missed_after=bare_after.missed_deadlines, rt_scheduling=bool(status and status.fifo),
                   guarded_stop_cycles_max=episodes.stop_cycles_max(), envelope_check_p50_ms=round(float(p50), 4),
                   envelope_check_p99_ms=round(float(p99), 4),
                   envelope_check_max_ms=round(float(cost_ms.max()), 4) if cost_ms.size else None)
    contacts = [t for t in episodes.touches if t["contacted"]]
    return {"mode": mode, "summary": summary,
            "details": {"realtime": status.message if status else "default scheduler (SCHED_OTHER), memory not locked",
                        "ur_rtde_threads": io_threads, "cpu": cpu, "isolation": isolation,
                        "gc_frozen_objects": frozen,
                        "bare_loop_before": dict(bare_before.summary(), miss_causes=bare_before.miss_causes,
                                                 worst_second_misses=bare_before.worst_second_misses),
                        "bare_loop_after": dict(bare_after.summary(), miss_causes=bare_after.miss_causes,
                                                worst_second_misses=bare_after.worst_second_misses),
                        "histogram_us": stats.histogram, "wake_latency_max_ms": stats.wake_latency_max_ms,
                        "step_time_max_ms": stats.step_time_max_ms, "touches": len(episodes.touches),
                        "contacts": len(contacts),
                        "contact_z_spread_mm": round(1e3 * float(np.ptp([t["contact_z_m"] for t in contacts])), 3)
                        if contacts else None,
                        "sample_age_ms_max": max((t["sample_age_ms"] for t in contacts), default=None),
                        "envelope_checks": int(cost_ms.size),
                        "envelope_check_mean_ms": round(float(cost_ms.mean()), 4) if cost_ms.size else None,
                        "loadavg_before_after": [round(load_before[0], 2), round(load_after[0], 2)]}}


def _nominal_tip_clearance(cfg, T_base_tool0) -> float:
    """Height (m) of the XELA fingertip taxels above the table top (world z = 0), from the nominal
    config as the real cell knows it; the simulated cell's true geometry differs a little."""
    import numpy as np

    from config.hand_geometry import T_gripper_finger, taxel_layout

    xela = next(s for s in cfg.tactile if s.kind == "xela")
    layout = taxel_layout(xela, cfg.gripper.finger)
    T = (cfg.geometry.T_world_ur5_base.matrix() @ T_base_tool0 @ cfg.ur5.T_tool0_gripper.matrix()
         @ T_gripper_finger(cfg.gripper, xela.finger, cfg.gripper.stroke_m))  # the feed's gripper stays open
    tip = layout.positions[layout.pad_taxels("tip")]
    return float((tip @ T[:3, :3].T + T[:3, 3])[:, 2].min())


def _zenoh_rtt(samples: int) -> tuple[float | None, float | None, str]:
    if samples <= 0:
        return None, None, "skipped (--zenoh-samples 0): reported null"
    try:
        module = importlib.import_module("bench.zenoh_rtt")
    except ModuleNotFoundError:
        return None, None, "bench/zenoh_rtt.py is not there (the Panda/Zenoh half provides it): reported null"
    try:
        result = module.measure_state_rtt(samples)
    except Exception as e:  # the colleague's half failing must not hide this benchmark's figures
        return None, None, f"bench.zenoh_rtt.measure_state_rtt({samples}) failed: {type(e).__name__}: {e}"
    return result["p50_ms"], result["p99_ms"], f"bench.zenoh_rtt.measure_state_rtt({samples})"


def main(argv: list[str]) -> int:
    args = _args(argv)
    from controller.rt_setup import pin_blas_threads

    blas = pin_blas_threads(1)
    from config.loader import load_config, shipped_path
    from sim_fakes.tactile import STOP, TactileFeedChannel

    cfg = load_config(shipped_path("sim"))
    channel = TactileFeedChannel(create=True)
    modes = ("off", "on") if args.rt == "both" else (args.rt,)
    feed = _start_feed(channel.name, lifetime_s=len(modes) * (args.seconds + 120))
    try:
        runs = [_run(mode, args, channel, feed, cfg) for mode in modes]
    finally:
        channel.buf[STOP] = 1.0  # ask the feed to stop
        try:
            feed.wait(5)
        except subprocess.TimeoutExpired:
            feed.kill()
        channel.close()
    p50, p99, zenoh_note = _zenoh_rtt(args.zenoh_samples)
    summary = dict(runs[-1]["summary"], zenoh_rtt_p50_ms=p50, zenoh_rtt_p99_ms=p99)
    result = {"summary": {k: summary[k] for k in SUMMARY_KEYS}, "runs": [r["summary"] for r in runs],
              "details": {"runs": runs, "blas": blas, "zenoh": zenoh_note, "hz": args.hz,
                          "seconds_per_run": args.seconds, "host": args.host, "cpus": os.cpu_count(),
                          "note": "shared 2-core VM: other work on the machine disturbs the timings",
                          "finished": time.strftime("%Y-%m-%dT%H:%M:%S")}}
    text = json.dumps(result, indent=2)
    Path(args.json).write_text(text + "\n")
    print(text)
    return 0
