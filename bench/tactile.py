"""``cell bench tactile``: the real tactile drivers against their protocol fakes at full rate.

The fakes (XELA slcan on a pty with frames paced at CAN wire speed, or the
xela_server WebSocket; Contactile on a pty at 1000 Hz) run in a child process
and press four taxels for 20 ms every 50 ms. In this process the real drivers
read them; one consumer thread per sensor takes frames from a subscriber queue
and timestamps each contact onset (normalised >= tau_f after a frame below it).
Latency = consumer time - the time the fake finished writing the first frame
that carries the press (CLOCK_MONOTONIC, valid across processes); the sensor's
sampling delay (up to one period) comes on top and is listed per sensor. A
``false_contact_frame`` is a frame in contact on a taxel nobody pressed. CPU per
sensor is its reader thread's CPU time over the wall time.

The Contactile stream is also timed frame by frame (``latency_every_frame``: the fake's
write of each frame to the consumer taking it, matched by the hub counter), which is what
``--baseline`` compares with: a bare pyserial reader of a 1 kHz pty stream of 32-byte frames
(``bench/_tactile_baseline.py``) in processes of its own, over the same window, with the same
priorities; ``baseline`` and ``ratios`` then hold both sides.
"""

import argparse
import contextlib
import gc
import json
import multiprocessing as mp
import os
import queue
import threading
import time

import numpy as np

from bench._gc_pauses import GcPauses
from bench._tactile_baseline import BareBaseline
from bench._tactile_peers import PeerPlan, pressed_taxels, robotiq_latency, run_peers, set_process_priority
from config.loader import load_config, shipped_path
from controller.rt_setup import freeze_heap
from drivers.tactile import ContactileSensor, XelaCanSensor, XelaServerSensor
from perception.tactile.normalise import normaliser_for


def _parse(argv):
    p = argparse.ArgumentParser(prog="cell bench tactile", description=__doc__.split("\n\n")[0])
    p.add_argument("--json", default=None, help="write the JSON result here too")
    p.add_argument("--seconds", type=float, default=10.0, help="measured streaming time (s)")
    p.add_argument("--xela-transport", choices=("slcan", "websocket"), default="slcan")
    p.add_argument("--baseline-samples", type=int, default=None, help="override tactile baseline_samples")
    p.add_argument("--corrupt-per-s", type=float, default=2.0, help="corrupt frames injected per second per sensor")
    p.add_argument("--robotiq-polls", type=int, default=200)
    p.add_argument("--rt-priority", type=int, default=0,
                   help="SCHED_FIFO priority of this (driver) process and all its threads (0: default scheduling)")
    p.add_argument("--peer-rt-priority", type=int, default=0,
                   help="SCHED_FIFO priority of the fake-device process (0: default); devices ignore host load")
    p.add_argument("--baseline", action="store_true",
                   help="beside the drivers, a bare pyserial reader of a 1 kHz pty stream in its own processes; "
                        "report both and the ratios")
    p.add_argument("--baseline-frame-bytes", type=int, default=32,
                   help="the bare stream's frame size (607: the Contactile frame's, for comparing drops)")
    p.add_argument("--contactile-only", action="store_true",
                   help="read only the Contactile (the XELA fake still runs): its own cost without the other reader")
    p.add_argument("--no-gc-freeze", action="store_true",
                   help="leave the start-up heap to the collector (the state before controller.rt_setup.freeze_heap)")
    p.add_argument("--seed", type=int, default=0)
    return p.parse_args(argv)


def _sensor_configs(config, args, ports):
    xela_cfg, ct_cfg = (next(s for s in config.tactile if s.name == n) for n in ("xela", "contactile"))
    common = {} if args.baseline_samples is None else {"baseline_samples": args.baseline_samples}
    if args.xela_transport == "websocket":
        xela_cfg = xela_cfg.model_copy(update={"transport": "websocket", "websocket_url": ports["xela"], **common})
    else:
        xela_cfg = xela_cfg.model_copy(update={"transport": "can", "can_interface": "slcan", "port": ports["xela"],
                                               **common})
    ct_cfg = ct_cfg.model_copy(update={"transport": "serial", "port": ports["contactile"], **common})
    return xela_cfg, ct_cfg


class Consumer:
    """Takes frames off a subscriber queue, timestamps contact onsets, flags false contacts."""

    def __init__(self, sensor, tau_f: float, pressed):
        self.sensor, self.tau_f = sensor, tau_f
        self.others = np.setdiff1d(np.arange(sensor.layout.count), pressed)
        self.queue = sensor.subscribe(maxsize=8192)
        self.events: list[tuple[int, int]] = []  # (consumer t_ns, driver frame t_ns)
        self.arrivals: list[tuple[int, int, int]] = []  # every frame: (consumer t_ns, driver frame t_ns, seq)
        self.false_contact_frames = 0  # frames with a contact on a taxel nobody pressed
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"consumer-{sensor.name}", daemon=True)

    def _run(self):
        touching = False
        while not self._stop.is_set():
            try:
                frame = self.queue.get(timeout=0.05)
            except queue.Empty:
                continue
            now = time.monotonic_ns()
            self.arrivals.append((now, frame.t_ns, frame.seq))
            contact = bool(frame.normalised.max() >= self.tau_f)
            if contact and not touching:
                self.events.append((now, frame.t_ns))
            if contact and frame.normalised[self.others].max() >= self.tau_f:
                self.false_contact_frames += 1
            touching = contact

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join(2.0)


def set_process_priority_default() -> None:
    """Back to normal scheduling once the measurement is over (the caller may be a test)."""
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    except (OSError, AttributeError):
        pass


def _thread_cpu_s(thread) -> float:
    return time.clock_gettime(time.pthread_getcpuclockid(thread.ident))


def _percentiles(values_ms):
    if not values_ms:
        return {"p50_ms": None, "p99_ms": None, "max_ms": None}
    v = np.asarray(values_ms)
    return {"p50_ms": round(float(np.percentile(v, 50)), 3), "p99_ms": round(float(np.percentile(v, 99)), 3),
            "max_ms": round(float(v.max()), 3)}


def _match(events, onsets):
    """Pair each onset event with the newest fake onset written before its frame was decoded."""
    writes = np.array([t for _, t in onsets], dtype=np.int64)
    latency, decode, unmatched, repeats, used = [], [], 0, 0, set()
    for t_event, t_frame in events:
        k = int(np.searchsorted(writes, t_frame, side="right")) - 1
        if k < 0:
            unmatched += 1
            continue
        if k in used:
            repeats += 1  # a second onset for one press: the contact flickered
            continue
        used.add(k)
        latency.append((t_event - writes[k]) / 1e6)
        decode.append((t_frame - writes[k]) / 1e6)
    return latency, decode, unmatched, repeats


def _per_frame(arrivals, writes) -> dict:
    """Write -> decoded and write -> consumer (ms) of every frame whose write the fake logged, and how
    many of those never reached the consumer (the ground truth for ``dropped`` + ``corrupt``)."""
    written = dict(writes)
    pairs = [(t_event, t_frame, written[seq]) for t_event, t_frame, seq in arrivals if seq in written]
    a = np.array(pairs, dtype=np.int64).reshape(-1, 3)
    never = len(set(written) - {seq for _, _, seq in arrivals})
    return {"frames": len(pairs), "written": len(written), "never_delivered": never,
            "write_to_consumer": _percentiles(((a[:, 0] - a[:, 2]) / 1e6).tolist()),
            "write_to_decoded": _percentiles(((a[:, 1] - a[:, 2]) / 1e6).tolist())}


def _ratio(a, b):
    return round(a / b, 2) if a is not None and b else None


def _compare(result: dict, bare: dict) -> dict:
    """The drivers' figures over the bare reader's, and the targets against it."""
    every = result["details"]["contactile"]["latency_every_frame"]["write_to_consumer"]
    base = bare["latency_write_to_read"]
    ratios = {"contactile_every_frame_p50": _ratio(every["p50_ms"], base["p50_ms"]),
              "contactile_every_frame_p99": _ratio(every["p99_ms"], base["p99_ms"]),
              "onset_p99": _ratio(result["summary"]["latency_p99_ms"], base["p99_ms"])}
    result["targets"].update({
        "contactile_p99_within_3x_bare": ratios["contactile_every_frame_p99"] is not None
        and ratios["contactile_every_frame_p99"] <= 3.0,
        "no_frames_dropped_any_sensor": result["summary"]["dropped_frames"] == 0})
    return ratios


def run(args) -> dict:
    config = load_config(shipped_path("sim"))
    bare = None
    plan = PeerPlan(config, args.xela_transport, press_period_s=0.05, press_duty_s=0.02, press_force_n=0.5,
                    corrupt_per_s=args.corrupt_per_s, seed=args.seed, rt_priority=args.peer_rt_priority)
    ctx = mp.get_context("spawn")
    t0 = ctx.Value("q", 0, lock=False)
    parent, child = ctx.Pipe()
    peers = ctx.Process(target=run_peers, args=(plan, child, t0), name="tactile-peers", daemon=True)
    peers.start()
    try:
        if not parent.poll(30):
            raise RuntimeError("the fake devices did not start within 30 s")
        ports = parent.recv()
        xela_cfg, ct_cfg = _sensor_configs(config, args, ports)
        finger = config.gripper.finger
        driver_scheduling = set_process_priority(args.rt_priority)  # before any thread: they inherit it
        xela = (XelaServerSensor(xela_cfg, finger, normaliser_for(xela_cfg)) if args.xela_transport == "websocket"
                else XelaCanSensor(xela_cfg, finger, normaliser_for(xela_cfg), slcan_settle_s=0.0))
        contactile = ContactileSensor(ct_cfg, finger, normaliser_for(ct_cfg))
        sensors = [contactile] if args.contactile_only else [xela, contactile]
        robotiq = robotiq_latency(config, ports["robotiq"], args.robotiq_polls)
        # The drivers are built: what lives now stays. Before the streams start: the collection that
        # precedes the freeze holds the interpreter lock for tens of ms (a reader would overflow its pty).
        frozen = 0 if args.no_gc_freeze else freeze_heap()
        with contextlib.ExitStack() as stack:
            baseline = None
            if args.baseline:
                baseline = stack.enter_context(BareBaseline(args.rt_priority, args.peer_rt_priority,
                                                            args.baseline_frame_bytes))
            for s in sensors:
                stack.enter_context(s)
                s.start()
            consumers = [stack.enter_context(Consumer(s, s.config.tau_f, pressed_taxels(config, s.name)[2]))
                         for s in sensors]
            gc_pauses = stack.enter_context(GcPauses())
            before = {s.name: s.health().counters for s in sensors}
            cpu0 = {s.name: _thread_cpu_s(s.reader.thread) for s in sensors}
            wall0 = time.monotonic()
            parent.send("mark")  # the fakes snapshot their overflow counters: startup bytes do not count
            if baseline is not None:
                baseline.mark()
            t0.value = time.monotonic_ns() + 100_000_000
            time.sleep(args.seconds)  # the measurement window: the threads do the work
            t0.value = 0  # release: no press straddles the end
            time.sleep(0.25)  # let the readers finish what is in flight
            wall = time.monotonic() - wall0
            cpu = {s.name: (_thread_cpu_s(s.reader.thread) - cpu0[s.name]) / wall * 100 for s in sensors}
            after = {s.name: s.health().counters for s in sensors}
            parent.send("end")  # the fakes snapshot their overflow counters: the same window as the drivers'
            bare = baseline.stop() if baseline is not None else None
            gc_summary = dict(gc_pauses.summary(), frozen_at_start=frozen)
            after["scheduling"] = {s.name: driver_scheduling for s in sensors}
        parent.send("stop")
        log = parent.recv() if parent.poll(10) else None
    finally:
        peers.join(5)
        if peers.is_alive():
            peers.terminate()
        set_process_priority_default()
        gc.unfreeze()  # the caller may be a test process that lives on
    result = _report(args, sensors, consumers, before, after, cpu, log, robotiq, wall)
    result["run"]["gc"] = gc_summary
    if bare is not None:
        result["baseline"], result["ratios"] = bare, _compare(result, bare)
    return result


def _report(args, sensors, consumers, before, after, cpu, log, robotiq, wall):
    details, all_latency = {}, []
    for s, c in zip(sensors, consumers):
        delta = {k: after[s.name].get(k, 0) - before[s.name].get(k, 0) for k in after[s.name]}
        onsets = log.onsets[s.name] if log else []
        latency, decode, unmatched, repeats = _match(c.events, onsets)
        all_latency += latency
        details[s.name] = {
            "transport": f"{s.config.transport}/{s.config.can_interface}" if s.config.transport == "can"
            else s.config.transport,
            "rate_hz": s.rate_hz, "taxels": s.layout.count, "frames": delta["frames"],
            "presses": len(onsets), "contact_events": len(latency), "unmatched_events": unmatched,
            "repeated_events": repeats, "false_contact_frames": c.false_contact_frames,
            "latency_write_to_consumer": _percentiles(latency), "latency_write_to_decoded": _percentiles(decode),
            "sampling_delay_max_ms": round(1000.0 / s.rate_hz, 3),
            "dropped": delta["dropped"], "corrupt_detected": delta["corrupt"], "rejected_frames": delta["rejected"],
            "late": delta["late"],
            "garbage_bytes": delta["garbage_bytes"], "corrupt_injected": log.injected[s.name] if log else None,
            "fake_frames_sent": log.frames[s.name] if log else None,
            "fake_overflow_bytes": log.overflow_bytes.get(s.name) if log else None,
            "reader_cpu_percent": round(cpu[s.name], 1), "reader_scheduling": after["scheduling"][s.name],
        }
        if s.name == "contactile" and log:  # the device counter is the driver's seq: every frame can be timed
            details[s.name]["latency_every_frame"] = _per_frame(c.arrivals, log.writes[s.name])
    lat = _percentiles(all_latency)
    summary = {"latency_p50_ms": lat["p50_ms"], "latency_p99_ms": lat["p99_ms"],
               "dropped_frames": int(sum(d["dropped"] for d in details.values())),
               "corrupt_frames_detected": int(sum(d["corrupt_detected"] for d in details.values())),
               "cpu_percent_per_sensor": {n: d["reader_cpu_percent"] for n, d in details.items()}}
    targets = {"latency_p99_below_5_ms": lat["p99_ms"] is not None and lat["p99_ms"] < 5.0,
               "no_frames_dropped_at_1000_hz": details["contactile"]["dropped"] == 0}
    sensors_read = [s.name for s in sensors]
    return {"summary": summary, "targets": targets, "details": details, "robotiq": robotiq,
            "run": {"seconds": round(wall, 2), "xela_transport": args.xela_transport, "sensors_read": sensors_read,
                    "corrupt_per_s": args.corrupt_per_s, "cpu_count": os.cpu_count(),
                    "load_average": [round(x, 2) for x in os.getloadavg()], "peer_process_cpu_s": log.cpu_s if log else None,
                    "peer_scheduling": log.scheduling if log else None}}


def main(argv: list[str]) -> int:
    args = _parse(argv)
    result = run(args)
    text = json.dumps(result, indent=2)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    print(text)
    return 0
