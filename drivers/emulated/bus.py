"""An ``smbus2.SMBus`` stand-in: ``i2c_rdwr`` with ``smbus2.i2c_msg`` objects,
``write_byte_data`` and ``read_byte_data``, routed to register models by address."""

from __future__ import annotations

import ctypes
import errno
import os
import threading

from smbus2 import i2c_msg
from smbus2.smbus2 import I2C_M_RD


class RegisterDevice:
    """A device with 256 byte registers and an auto-incrementing register pointer, the
    common I2C register protocol. Subclasses react to writes and refresh registers
    before reads."""

    def __init__(self) -> None:
        self.regs = bytearray(256)
        self.pointer = 0

    def on_write(self, register: int, value: int) -> None:
        self.regs[register] = value

    def on_read(self, register: int, length: int) -> bytes:
        return bytes(self.regs[(register + i) & 0xFF] for i in range(length))

    def write(self, data: bytes) -> None:
        """A write transaction: the register pointer, then values for successive registers."""
        if not data:
            return
        self.pointer = data[0]
        for i, value in enumerate(data[1:]):
            self.on_write((self.pointer + i) & 0xFF, value)

    def read(self, length: int, repeated_start: bool) -> bytes:
        """A read transaction from the pointer; ``repeated_start`` when it followed a write
        in the same combined transaction (no STOP in between)."""
        out = self.on_read(self.pointer, length)
        self.pointer = (self.pointer + length) & 0xFF
        return out

    def answers(self) -> bool:
        """False while the device NACKs its address (e.g. busy re-initialising)."""
        return True


def _nack(address: int) -> OSError:
    return OSError(errno.EREMOTEIO, os.strerror(errno.EREMOTEIO) + f" (no ACK from 0x{address:02x})")


class EmulatedBus:
    """One I2C bus of register models, safe to share between threads like a real bus
    (each call is one atomic transfer)."""

    def __init__(self, devices: dict[int, RegisterDevice]) -> None:
        self.devices = devices
        self.lock = threading.Lock()
        self.transfers = 0

    def _device(self, address: int) -> RegisterDevice:
        dev = self.devices.get(address)
        if dev is None or not dev.answers():
            raise _nack(address)
        return dev

    def i2c_rdwr(self, *msgs: i2c_msg) -> None:
        with self.lock:
            self.transfers += 1
            for i, msg in enumerate(msgs):
                dev = self._device(msg.addr)
                if msg.flags & I2C_M_RD:
                    data = dev.read(msg.len, repeated_start=i > 0)
                    ctypes.memmove(msg.buf, data, msg.len)
                else:
                    dev.write(bytes(msg))

    def write_byte_data(self, i2c_addr: int, register: int, value: int, force: bool | None = None) -> None:
        with self.lock:
            self.transfers += 1
            self._device(i2c_addr).write(bytes([register, value]))

    def read_byte_data(self, i2c_addr: int, register: int, force: bool | None = None) -> int:
        # SMBus "read byte data" is a combined transaction: write the register, repeated start, read
        with self.lock:
            self.transfers += 1
            dev = self._device(i2c_addr)
            dev.write(bytes([register]))
            return dev.read(1, repeated_start=True)[0]

    def close(self) -> None:
        pass
