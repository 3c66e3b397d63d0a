"""What ``cell doctor`` checks: serial ports, USB devices (pyusb), network services and cameras, as findings with fixes."""

from core.exports import lazy_exports

_EXPORTS = {
    "camera_findings": "camera",
    "network_findings": "network",
    "device_findings": "device_probes",
    "panda_bridge_finding": "panda_probe",
    "SerialPort": "serial_ports",
    "list_serial_ports": "serial_ports",
    "serial_findings": "serial_ports",
    "Finding": "types",
    "UsbAdapter": "usb",
    "list_usb_devices": "usb",
    "usb_findings": "usb",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
