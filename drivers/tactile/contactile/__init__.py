"""Contactile PapillArray: the PTS controller's serial framing, tables and the sensor driver."""
