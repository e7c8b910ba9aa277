"""RadioPort over pyserial: the real SiK radio on a USB/UART serial port.

Non-blocking reads (timeout=0): read() returns whatever bytes are waiting, possibly b"".
Any pyserial URL works (e.g. "/dev/ttyUSB0", "loop://" for tests, "socket://host:port").
SiK radios default to 57600 baud 8N1.
"""

from __future__ import annotations

import serial

SIK_DEFAULT_BAUD = 57600  # SiK firmware SERIAL_SPEED default (57 = 57600 baud)


class SerialRadioPort:
    """spibot.devices.RadioPort over a serial port (or any pyserial URL)."""

    def __init__(
        self,
        port: str,
        baud: int = SIK_DEFAULT_BAUD,
        timeout: float = 0.0,
        write_timeout: float | None = 0.5,
    ) -> None:
        # write_timeout bounds a stuck port (no CTS / unplugged) instead of hanging the loop.
        self._serial = serial.serial_for_url(
            port, baudrate=baud, timeout=timeout, write_timeout=write_timeout
        )
        self.bytes_written = 0
        self.bytes_read = 0
        self.write_errors = 0

    def write(self, data: bytes) -> None:
        try:
            self.bytes_written += self._serial.write(data) or 0
        except serial.SerialTimeoutException:
            self.write_errors += 1  # the radio's buffer is full: the frame is lost, like SiK

    def read(self) -> bytes:
        waiting = self._serial.in_waiting
        if not waiting:
            return b""
        data = self._serial.read(waiting)
        self.bytes_read += len(data)
        return data

    def close(self) -> None:
        self._serial.close()

    def __enter__(self) -> SerialRadioPort:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
