"""PackML-style operating states of the cell, the commands that move between them, and the
transition table, as data.

Acting states (Starting, Completing, Holding, Unholding, Stopping, Aborting, Clearing,
Resetting) end by themselves with a state-complete (``SC``) event; wait states (Idle,
Execute, Held, Complete, Stopped, Aborted) change only on a command or an event. A fault
never escalates a state on its own: it holds the cell, and only an operator aborts.

PackML (ISA-TR88.00.02) also has Suspended/Suspending; the cell has nothing to starve
or block it, so they are left out.
"""

from enum import Enum


class State(str, Enum):
    IDLE = "idle"
    STARTING = "starting"
    EXECUTE = "execute"
    COMPLETING = "completing"
    COMPLETE = "complete"
    HOLDING = "holding"
    HELD = "held"
    UNHOLDING = "unholding"
    STOPPING = "stopping"
    STOPPED = "stopped"
    ABORTING = "aborting"
    ABORTED = "aborted"
    CLEARING = "clearing"
    RESETTING = "resetting"


class Command(str, Enum):
    """What an operator may ask for (the console, Ctrl-C, later the Zenoh command queryables)."""

    START = "start"
    HOLD = "hold"
    RESUME = "resume"  # PackML's Unhold
    STOP = "stop"
    ABORT = "abort"
    CLEAR = "clear"
    RESET = "reset"
    CONFIRM = "confirm"  # answers an operator confirmation; changes no state


class Internal(str, Enum):
    """Events the supervisor raises itself."""

    SC = "state_complete"  # an acting state finished its work
    FAULT = "fault"  # a driver fault, stale device, phase failure or timeout: hold with the reason


ACTING = {State.STARTING, State.COMPLETING, State.HOLDING, State.UNHOLDING, State.STOPPING,
          State.ABORTING, State.CLEARING, State.RESETTING}
FINAL = {State.COMPLETE, State.STOPPED, State.ABORTED}  # a run may end here

_ANY_BUT_ABORT = set(State) - {State.ABORTING, State.ABORTED, State.CLEARING}
_STOPPABLE = _ANY_BUT_ABORT - {State.STOPPING, State.STOPPED}

TRANSITIONS: dict[tuple[State, Command | Internal], State] = {
    (State.IDLE, Command.START): State.STARTING,
    (State.STARTING, Internal.SC): State.EXECUTE,
    (State.EXECUTE, Internal.SC): State.COMPLETING,
    (State.COMPLETING, Internal.SC): State.COMPLETE,
    (State.COMPLETE, Command.RESET): State.RESETTING,
    (State.STOPPED, Command.RESET): State.RESETTING,
    (State.RESETTING, Internal.SC): State.IDLE,
    (State.EXECUTE, Command.HOLD): State.HOLDING,
    (State.STARTING, Command.HOLD): State.HOLDING,
    (State.UNHOLDING, Command.HOLD): State.HOLDING,
    (State.EXECUTE, Internal.FAULT): State.HOLDING,
    (State.STARTING, Internal.FAULT): State.HOLDING,
    (State.UNHOLDING, Internal.FAULT): State.HOLDING,
    (State.HOLDING, Internal.SC): State.HELD,
    (State.HELD, Command.RESUME): State.UNHOLDING,
    (State.UNHOLDING, Internal.SC): State.EXECUTE,
    (State.STOPPING, Internal.SC): State.STOPPED,
    (State.ABORTING, Internal.SC): State.ABORTED,
    (State.ABORTED, Command.CLEAR): State.CLEARING,
    (State.CLEARING, Internal.SC): State.STOPPED,
}
TRANSITIONS.update({(s, Command.STOP): State.STOPPING for s in _STOPPABLE})
TRANSITIONS.update({(s, Command.ABORT): State.ABORTING for s in _ANY_BUT_ABORT | {State.CLEARING}})

_WHAT_TO_DO = {
    State.IDLE: "start it first (`start`)",
    State.EXECUTE: "hold, stop or abort it",
    State.HELD: "resume, stop or abort it",
    State.COMPLETE: "reset it for another cycle",
    State.STOPPED: "reset it",
    State.ABORTED: "clear it (`clear`), then reset",
}


def next_state(state: State, event: Command | Internal) -> State | None:
    """The state ``event`` leads to from ``state``; None: the event is refused there."""
    return TRANSITIONS.get((state, event))


def refusal(state: State, command: Command) -> str:
    """Why ``command`` is refused in ``state``, and what the operator can do instead."""
    if command is Command.CONFIRM:
        return "no operator confirmation is pending"
    if state in ACTING:
        return f"the cell is {state.value}; wait until it settles, or abort"
    return f"`{command.value}` is not possible while the cell is {state.value}; {_WHAT_TO_DO[state]}"
