"""Load a cell configuration file and turn every problem into a readable line.

Each line names the field path, the value found and what was expected, so that
``cell config validate`` can print it and a technician can fix it.
"""

from importlib import resources
from pathlib import Path

import yaml
from pydantic import ValidationError

from config.calibration import apply_extrinsic_file
from config.schema import CellConfig
from core.errors import ConfigError

SHIPPED = {"sim": "sim.yaml", "cell": "cell.yaml"}


def shipped_path(name: str) -> Path:
    """Path of a YAML file shipped inside the config package ('sim' or 'cell')."""
    return Path(str(resources.files("config").joinpath(SHIPPED[name])))


def read_yaml(path: Path) -> dict:
    """Parse YAML; a syntax error names the line and column (1-based)."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read config file {path}: {exc.strerror}; check the path") from exc
    try:
        data = yaml.safe_load(text)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"line {mark.line + 1}, column {mark.column + 1}" if mark else "unknown position"
        raise ConfigError(f"{path}: YAML syntax error at {where}: {exc.problem}") from exc
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping of sections at the top level, got {type(data).__name__}")
    return data


def describe_errors(exc: ValidationError) -> list[str]:
    """One line per problem: ``field.path: value X: expectation``."""
    lines = []
    for err in exc.errors():
        path = ".".join(str(p) for p in err["loc"]) or "(top level)"
        value = err.get("input")
        shown = repr(value) if not isinstance(value, dict) else "{...}"
        if len(shown) > 80:
            shown = shown[:77] + "..."
        message = err["msg"].removeprefix("Value error, ")
        if err["type"] == "extra_forbidden":
            message = "unknown key; remove it or check its spelling"
        lines.append(f"{path}: value {shown}: {message}")
    return lines


def parse_config(data: dict, source: str = "<dict>") -> CellConfig:
    """Validate a mapping; raise ConfigError listing every problem."""
    try:
        return CellConfig.model_validate(data)
    except ValidationError as exc:
        lines = describe_errors(exc)
        raise ConfigError(f"{source}: {len(lines)} error(s)\n" + "\n".join(lines)) from exc


def load_config(path: str | Path) -> CellConfig:
    """Read and validate a cell configuration file."""
    return apply_extrinsic_file(parse_config(read_yaml(Path(path)), str(path)), Path(path).parent)
