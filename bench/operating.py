"""``cell bench operating``: how fast a remote operator's command acts on the cell.

A supervisor with the operating session on TCP loopback runs an endless explore phase on
scripted devices; a station in its own process (the real CellClient) follows the status and
sends ``hold``, waits for Held, sends ``resume``, waits for Execute, ``--trials`` times, then
``abort``. Per command: the reply latency (query sent -> reply) and the act latency (query sent
-> the status showing the new acting state arrived at the station). Target: act p99 < 0.5 s.
"""

import argparse
import json
import multiprocessing as mp
import os
import queue
import threading
import time

import numpy as np

from config.loader import load_config, shipped_path
from config.operating import OperatingConfig
from controller.operating import CellClient, attach
from controller.supervisor import Command, RunRecord, Supervisor
from drivers.interfaces import Health
from sim_fakes.panda import free_tcp_endpoint

TARGET_ACT_P99_S = 0.5


class _Devices:
    """Always healthy, instant: the benchmark measures the operating path, not the robots."""

    def start(self): pass
    def stop_motion(self): pass
    def safe_home(self): pass
    def recover(self): pass
    def sim_time_s(self): return None
    def close(self): pass

    def health(self):
        return {"ur5": Health(True, "ok", ""), "panda": Health(True, "ok", "")}


class _EndlessExplore:
    name = "explore"

    def enter(self, ctx): pass
    def exit(self, ctx): pass

    def run(self, ctx):
        while True:  # until a hold or abort interrupts it
            ctx.action("view")
            time.sleep(0.02)  # a simulated robot action's duration


def _station(endpoint, cell, trials, seed, results) -> None:
    rng = np.random.default_rng(seed)
    arrivals, arrived = [], threading.Condition()  # (t, state) of every status, in arrival order

    def on_status(status):
        with arrived:
            arrivals.append((time.monotonic(), status.get("state")))
            arrived.notify_all()

    def wait_state(state, since, timeout_s=10.0):
        """When the first status showing ``state`` arrived after ``since`` (acting states pass quickly)."""
        deadline = time.monotonic() + timeout_s
        with arrived:
            while True:
                hits = [t for t, s in arrivals if s == state and t >= since]
                if hits:
                    return hits[0]
                if not arrived.wait(max(0.0, deadline - time.monotonic())):
                    raise TimeoutError(f"no status {state} within {timeout_s} s")

    out = {"hold": [], "resume": [], "abort": []}
    with CellClient(endpoint, cell) as client:
        client.follow(on_status)
        client.status()
        wait_state("execute", 0.0)
        for _ in range(trials):
            for word, acting, settled in (("hold", "holding", "held"), ("resume", "unholding", "execute")):
                time.sleep(float(rng.uniform(0.0, 0.05)))  # at a random point of the phase's action
                t0 = time.monotonic()
                reply = client.command(word, source="bench")
                t_act = wait_state(acting, t0) if reply.accepted else time.monotonic()
                out[word].append({"reply_s": reply.latency_s, "act_s": t_act - t0, "accepted": reply.accepted})
                wait_state(settled, t0)
        t0 = time.monotonic()
        reply = client.command("abort", source="bench")
        out["abort"].append({"reply_s": reply.latency_s, "act_s": wait_state("aborting", t0) - t0,
                             "accepted": reply.accepted})
    results.put(out)


def _stats(rows) -> dict:
    act, rep = np.array([r["act_s"] for r in rows]), np.array([r["reply_s"] for r in rows])
    return {"n": len(rows), "accepted": sum(r["accepted"] for r in rows),
            "act_p50_ms": round(float(np.percentile(act, 50)) * 1e3, 2),
            "act_p99_ms": round(float(np.percentile(act, 99)) * 1e3, 2), "act_max_ms": round(float(act.max()) * 1e3, 2),
            "reply_p50_ms": round(float(np.percentile(rep, 50)) * 1e3, 2),
            "reply_p99_ms": round(float(np.percentile(rep, 99)) * 1e3, 2)}


def run(trials: int, seed: int, runs_dir: str) -> dict:
    config = load_config(shipped_path("sim"))
    config = config.model_copy(update={"operating": OperatingConfig(enabled=True, listen=[free_tcp_endpoint()],
                                                                    record=False)})
    os.makedirs(runs_dir, exist_ok=True)
    record = RunRecord.create(runs_dir, config_yaml="name: bench\n", label="bench-operating")
    sup = Supervisor([_EndlessExplore()], _Devices(), record)
    ctx = mp.get_context("spawn")
    results = ctx.Queue()
    with attach(sup, config, record) as operating:
        station = ctx.Process(target=_station, args=(config.operating.client_endpoint(), operating.cell_id, trials,
                                                     seed, results), daemon=True)
        station.start()
        sup.post_nowait(Command.START, source="bench")
        loop = threading.Thread(target=sup.run, daemon=True)
        loop.start()
        out = None
        while out is None:
            try:
                out = results.get(timeout=0.5)
            except queue.Empty:
                if not station.is_alive():
                    sup.post_nowait(Command.ABORT, source="bench: the station died")
                    loop.join(10)
                    raise RuntimeError(f"the station process ended (exit {station.exitcode}) without results")
        loop.join(30)
        station.join(10)
    record.close()
    every = out["hold"] + out["resume"] + out["abort"]
    worst = max(r["act_s"] for r in every)
    return {"bench": "operating", "trials": trials, "seed": seed, "load_avg_1m": round(os.getloadavg()[0], 2),
            "hold": _stats(out["hold"]), "resume": _stats(out["resume"]), "abort": _stats(out["abort"]),
            "all": _stats(every), "target_act_p99_ms": TARGET_ACT_P99_S * 1e3,
            "target_met": bool(np.percentile([r["act_s"] for r in every], 99) < TARGET_ACT_P99_S),
            "worst_act_ms": round(worst * 1e3, 2)}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="cell bench operating", description=__doc__.splitlines()[0])
    p.add_argument("--trials", type=int, default=20, help="hold/resume pairs")
    p.add_argument("--seed", type=int, default=0, help="seeds the station's random waits before each command")
    p.add_argument("--runs-dir", default="runs/bench", help="where the benchmark's run directory goes")
    p.add_argument("--json", default=None, help="also write the result to this file")
    args = p.parse_args(argv)
    result = run(args.trials, args.seed, args.runs_dir)
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        with open(args.json, "w") as f:
            f.write(text + "\n")
    return 0
