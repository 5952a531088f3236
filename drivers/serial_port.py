"""Serial ports by pyserial URL (``/dev/ttyUSB0``, ``socket://host:port``, ``loop://``),
opened with errors that say what to check."""

from __future__ import annotations

import contextlib
import errno
from collections.abc import Callable

import serial

from drivers.errors import DeviceError

SerialFactory = Callable[..., serial.SerialBase]


def open_serial(
    url: str,
    baud: int,
    name: str = "serial device",
    timeout_s: float = 0.05,
    factory: SerialFactory = serial.serial_for_url,
) -> serial.SerialBase:
    """An open port in raw 8N1 at ``baud``; reads return after ``timeout_s`` at the latest.
    ``factory`` is pyserial's ``serial_for_url`` unless a test hands in another."""
    try:
        port = factory(url, baudrate=baud, timeout=timeout_s, exclusive=True, do_not_open=True)
    except ValueError as exc:
        raise DeviceError(f"{name}: {url!r} is not a serial port or pyserial URL ({exc})") from None
    try:
        port.open()
    except serial.SerialException as exc:
        raise DeviceError(_explain(url, name, exc)) from None
    if hasattr(port, "set_low_latency_mode"):
        # USB adapters hold bytes up to their latency timer (16 ms by default) otherwise
        with contextlib.suppress(OSError, ValueError, NotImplementedError):
            port.set_low_latency_mode(True)
    return port


def _explain(url: str, name: str, exc: serial.SerialException) -> str:
    code = exc.errno if isinstance(exc.errno, int) else getattr(exc.__context__, "errno", None)
    text = str(exc)
    if code == errno.ENOENT or "No such file" in text:
        return (
            f"{name}: no such serial port {url}: check the cable and the adapter, and the port name "
            "(`ls /dev/ttyUSB* /dev/ttyACM* /dev/serial*`)"
        )
    if code == errno.EACCES or "Permission denied" in text:
        return (
            f"{name}: permission denied on {url}: add your user to the dialout group "
            "(`sudo usermod -aG dialout $USER`, then log in again)"
        )
    if code == errno.EBUSY or "exclusively lock" in text or "busy" in text.lower():
        return f"{name}: {url} is in use by another program: close it (`fuser {url}` names it)"
    if "Connection refused" in text or code == errno.ECONNREFUSED:
        return f"{name}: nothing listens at {url}: check the host, port and the bridge running there"
    return f"{name}: cannot open {url} ({text})"
