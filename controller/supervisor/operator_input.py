"""Operator commands typed at the supervisor's terminal: one word per line (or its first letter)."""

import threading

from controller.supervisor.states import Command

WORDS = {c.value: c for c in Command} | {c.value[0]: c for c in (Command.HOLD, Command.RESUME, Command.ABORT,
                                                                   Command.CONFIRM)}


def parse_command(line: str) -> Command | None:
    return WORDS.get(line.strip().lower())


def read_commands(stream, supervisor, *, echo=print) -> threading.Thread:
    """Post every command read from ``stream`` until it ends; unknown words get a hint."""

    def loop():
        for line in stream:
            if not line.strip():
                continue
            command = parse_command(line)
            if command is None:
                echo(f"unknown command {line.strip()!r}; use one of: {', '.join(c.value for c in Command)}")
                continue
            reply = supervisor.post(command, source="terminal")
            echo(f"{command.value}: " + ("accepted" if reply.accepted else f"refused ({reply.reason})"))

    thread = threading.Thread(target=loop, name="operator-input", daemon=True)
    thread.start()
    return thread
