"""The operating session's key expressions (the source of truth; docs/operating.md lists them).

    cell/<id>/status            publisher + queryable (late joiners ask for the current status)
    cell/<id>/cmd/<command>     queryable: JSON request -> JSON reply (accepted / refused with the reason)
    cell/<id>/alive/supervisor  liveliness token while the supervisor serves
    cell/<id>/alive/device/<n>  liveliness token while device <n> reports healthy
"""

STATUS_SCHEMA = "cell.status/1"
REPLY_SCHEMA = "cell.command_reply/1"


def status_key(cell_id: str) -> str:
    return f"cell/{cell_id}/status"


def command_key(cell_id: str, command: str = "*") -> str:
    return f"cell/{cell_id}/cmd/{command}"


def alive_key(cell_id: str, name: str = "**") -> str:
    return f"cell/{cell_id}/alive/{name}"


def device_alive_key(cell_id: str, device: str) -> str:
    return alive_key(cell_id, f"device/{device}")


def command_of(key: str) -> str:
    """The command word at the end of a command key (``cell/x/cmd/hold`` -> ``hold``)."""
    return key.rsplit("/", 1)[-1]
