"""diagnostic_msgs helpers."""

from typing import Dict

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR


def status_array(stamp, name: str, level: bytes, message: str,
                 values: Dict[str, object]) -> DiagnosticArray:
    """Build a one-status DiagnosticArray (floats printed with full precision)."""
    status = DiagnosticStatus(level=level, name=name, message=message,
                              hardware_id='auv_smc_ros')
    status.values = [KeyValue(key=str(k), value=repr(v) if isinstance(v, float) else str(v))
                     for k, v in values.items()]
    array = DiagnosticArray()
    array.header.stamp = stamp
    array.status = [status]
    return array
