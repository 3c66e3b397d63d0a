"""``cell run``: one cycle of the cell under the supervisor, start to report.

    record = RunRecord.create(...)  or  RunRecord.open(--resume)
    devices = the simulated cell behind the real client stacks (--sim), or the real cell
    phases = declutter, explore, reconstruct, estimate[, calibrate]
    Supervisor(phases, devices, record).run()

SIGINT and SIGTERM ask for a controlled stop (the robots stop, the run directory closes,
``--resume`` works); a second one aborts. Without a terminal to answer a hold, a held cell
ends the process held (``supervisor.on_hold: auto``): nothing is escalated, the run stays
resumable and the exit code says so.
"""

import signal
import sys
import threading
from dataclasses import asdict, dataclass
from pathlib import Path

import yaml

from config.schema import CellConfig
from controller.supervisor import Command, PhasePolicy, RunRecord, State, Supervisor
from controller.supervisor.console import ConsoleProgress
from controller.supervisor.operator_input import read_commands
from core.errors import CellError, ConfigError

EXIT_CODES = {State.COMPLETE: 0, State.STOPPED: 4, State.ABORTED: 5, State.HELD: 3}


# `cell run --sim` goes through the same driver code as the real cell; "direct" (the simulated
# devices in this process, no fakes, no child processes) is for tests and quick experiments.
SIM_STACKS = ("protocol", "direct")
DEFAULT_SIM_STACK = "protocol"


@dataclass
class Job:
    """What the operator asked for; written as job.json so ``--resume`` repeats it exactly."""

    sim: bool
    seed: int
    category: str | None = None  # the target's category (the reconstruction network's); sim: the scene's
    stack: str = DEFAULT_SIM_STACK  # sim: "protocol" (real client stacks, fakes) or "direct" (in process)


@dataclass
class CycleOutcome:
    state: State
    run_dir: Path
    reason: str

    @property
    def exit_code(self) -> int:
        return EXIT_CODES.get(self.state, 1)


def policies(config: CellConfig) -> dict[str, PhasePolicy]:
    """Each phase's limits; an ambiguity round's phases (``explore.r1`` ...) take their stage's."""
    from controller.phases.rounds import round_names, stage_of

    names = list(config.supervisor.phases) + round_names(config.supervisor.ambiguity_rounds)
    limits = config.supervisor.phases
    return {name: PhasePolicy(timeout_s=limits[stage_of(name)].timeout_s, retries=limits[stage_of(name)].retries)
            for name in names if stage_of(name) in limits}


def open_record(config: CellConfig, job: Job, runs_dir: Path, resume: Path | None) -> tuple[RunRecord, CellConfig, Job]:
    """A new run directory, or the one to resume with the config and job it was started with."""
    if resume is None:
        record = RunRecord.create(runs_dir, config_yaml=yaml.safe_dump(config.model_dump(mode="json"), sort_keys=False),
                                  label="sim" if job.sim else "cell")
        record.write_json("job", "job.json", asdict(job))
        return record, config, job
    from config.loader import load_config

    record = RunRecord.open(resume)
    try:
        saved = Job(**record.read_json("job", "job.json"))
    except FileNotFoundError as exc:
        raise ConfigError(f"--resume {resume}: no job/job.json; this run cannot be resumed") from exc
    return record, load_config(record.path / "config.yaml"), saved


def run_cycle(config: CellConfig, job: Job, *, runs_dir: Path, resume: Path | None = None,
              build_devices=None, build_phases=None, interactive: bool | None = None,
              on_supervisor=None) -> CycleOutcome:
    """Run one cycle; ``build_devices(config, job, run_dir)`` and ``build_phases(config, job, devices)``
    default to the cell's own (``controller.assembly``, ``controller.phases``). ``on_supervisor(sup,
    devices)`` is called before the start (an embedding program's or a test's hook: listeners, commands)."""
    record, config, job = open_record(config, job, runs_dir, resume)
    if build_devices is None:
        from controller.assembly import build_cell as build_devices
    if build_phases is None:
        from controller.phases import cycle_phases as build_phases
    interactive = sys.stdin.isatty() if interactive is None else interactive
    on_hold = config.supervisor.on_hold
    hold_exits = on_hold == "exit" or (on_hold == "auto" and not interactive)
    devices = build_devices(config, job, record.path)
    try:
        phases = build_phases(config, job, devices)
        progress = ConsoleProgress([p.name for p in phases])
        from controller.report import write_report

        sup = Supervisor(phases, devices, record, policies=policies(config), listeners=[progress],
                         on_complete=lambda s: write_report(s, config, job))
        if on_supervisor is not None:
            on_supervisor(sup, devices)
        previous = _handle_signals(sup)
        if interactive:
            read_commands(sys.stdin, sup)
        from controller import operating

        try:
            with operating.attach(sup, config, record):  # status, commands over Zenoh; run.rrd at the end
                sup.post_nowait(Command.START, source="cell run")
                state = sup.run(hold_exits=hold_exits)
        finally:
            _restore_signals(previous)
            progress.close()
        if state is State.HELD:
            record.event("exit_held", reason=sup.reason)
        return CycleOutcome(state, record.path, sup.reason)
    finally:
        devices.close()
        record.event("closed")
        record.close()


def _handle_signals(sup: Supervisor):
    """First SIGINT/SIGTERM: stop; the next: abort. Only from the main thread (signals' rule)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    count = {"n": 0}

    def handler(signum, _frame):
        count["n"] += 1
        command = Command.STOP if count["n"] == 1 else Command.ABORT
        sup.post_nowait(command, source=signal.Signals(signum).name)

    return {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}


def _restore_signals(previous) -> None:
    for signum, handler in (previous or {}).items():
        signal.signal(signum, handler)


def describe(outcome: CycleOutcome) -> str:
    where = f"run directory {outcome.run_dir}"
    if outcome.state is State.COMPLETE:
        return f"cycle complete; report: {outcome.run_dir / 'report.md'} ({where})"
    if outcome.state is State.HELD:
        return (f"cell held: {outcome.reason}; nothing was lost. Fix the cause, then "
                f"`cell run --resume {outcome.run_dir}` ({where})")
    return f"cycle {outcome.state.value}: {outcome.reason} ({where}); `cell run --resume {outcome.run_dir}` continues"


def check_resume_dir(path: str | None) -> Path | None:
    if path is None:
        return None
    p = Path(path)
    if not p.is_dir():
        raise CellError(f"--resume {path}: no such run directory; give one that `cell run` wrote under runs/")
    return p
