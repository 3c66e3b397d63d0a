"""The gripper and tactile drivers from the configuration, with perception's normaliser
injected (drivers never import perception; the assembly joins them)."""

from config.schema import CellConfig
from core.errors import ConfigError
from drivers.gripper import RobotiqGripper
from drivers.tactile import ContactileSensor, xela_sensor
from perception.tactile.normalise import normaliser_for


def tactile_sensors(config: CellConfig) -> list:
    sensors = []
    for sensor in config.tactile:
        if sensor.kind == "xela":
            sensors.append(xela_sensor(sensor, config.gripper.finger, normaliser_for(sensor)))
        elif sensor.kind == "contactile":
            sensors.append(ContactileSensor(sensor, config.gripper.finger, normaliser_for(sensor)))
        else:
            raise ConfigError(f"tactile {sensor.name}: kind {sensor.kind!r} has no driver")
    return sensors


def gripper(config: CellConfig) -> RobotiqGripper:
    return RobotiqGripper(config.gripper)
