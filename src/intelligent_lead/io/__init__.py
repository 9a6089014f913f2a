"""io: logs and devices.

Modules: :mod:`~intelligent_lead.io.bag` (MCAP logs), :mod:`~intelligent_lead.io.config_json`
(configuration dataclasses ⇄ JSON), :mod:`~intelligent_lead.io.ros_convert`
and :mod:`~intelligent_lead.io.msgdefs` (ROS 2 message conversion),
:mod:`~intelligent_lead.io.serial_port` (serial ports; ``[drivers]`` extra) and the
:mod:`~intelligent_lead.io.drivers` package.
"""

__all__ = [
    "bag",
    "config_json",
    "drivers",
    "foxglove",
    "mcap_crc",
    "msgdefs",
    "ros_convert",
    "serial_port",
    "stamps",
]
"""The public modules (imported on use, not here: each pulls only what it needs)."""
