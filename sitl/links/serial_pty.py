"""A serial MAVLink link on a pseudo-terminal, throttled to the UART's real byte rate.

The client opens the pty's slave (``/dev/pts/N`` or a stable symlink) like ``/dev/ttyAMA0`` on
the Pi. A pty moves bytes instantly, so both directions are metered here in SITL time: a UART
at ``baud`` with 8N1 framing carries ``baud / 10`` bytes/s. An outgoing frame leaves when the
UART has finished the bytes queued before it; an incoming chunk is handed to the server when its
last byte would have arrived. Outgoing frames that would wait more than ``tx_buffer_s`` are
dropped and counted (PX4 skips a stream message when the TX buffer has no room for it).
"""

from __future__ import annotations

import errno
import os
import termios
import tty

from sitl.links.base import Link
from sitl.links.faults import LinkFaults

BITS_PER_BYTE_8N1 = 10
STANDARD_BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 921600, 1000000, 1500000, 2000000, 3000000)


class PtySerialLink(Link):
    keep_order = True

    def __init__(
        self,
        name: str,
        baud: int = 921600,
        *,
        symlink_path: str | None = None,
        tx_buffer_s: float = 0.05,
        faults_in: LinkFaults | None = None,
        faults_out: LinkFaults | None = None,
    ) -> None:
        super().__init__(name, faults_in, faults_out)
        if baud not in STANDARD_BAUDS:
            raise ValueError(f"{name}: unsupported baud {baud}; use one of {', '.join(map(str, STANDARD_BAUDS))}")
        self.baud = baud
        self.bytes_per_s = baud / BITS_PER_BYTE_8N1
        self.budget_b_s = baud / 20.0           # PX4: MAV_x_RATE 0 -> baud/20
        self._tx_buffer_s = tx_buffer_s
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave, termios.TCSANOW)
        tty.setraw(self._master, termios.TCSANOW)
        os.set_blocking(self._master, False)
        self.device = os.ttyname(self._slave)
        self.symlink_path = symlink_path
        if symlink_path:
            if os.path.islink(symlink_path):
                os.unlink(symlink_path)
            elif os.path.exists(symlink_path):
                self.close()
                raise FileExistsError(f"{name}: {symlink_path} exists and is not a symlink; refusing to replace it")
            os.symlink(self.device, symlink_path)
        self._tx_free_s = 0.0
        self._rx_free_s = 0.0

    @property
    def path(self) -> str:
        return self.symlink_path or self.device

    def describe(self) -> str:
        return f"{self.name}: serial {self.path} ({self.device}) at {self.baud} baud 8N1"

    def _byte_time(self, n: int) -> float:
        return n / self.bytes_per_s

    def _read_os(self, now_s: float) -> list[bytes]:
        out: list[bytes] = []
        while True:
            try:
                data = os.read(self._master, 4096)
            except BlockingIOError:
                return out
            except OSError as exc:
                if exc.errno != errno.EIO:   # EIO: no client has the slave open
                    self.stats.os_errors += 1
                    self.stats.last_error = str(exc)
                return out
            if not data:
                return out
            out.append(data)

    def _arrival_s(self, now_s: float, data: bytes) -> float:
        self._rx_free_s = max(self._rx_free_s, now_s) + self._byte_time(len(data))
        return self._rx_free_s

    def _enqueue_out(self, data: bytes, due_s: float) -> None:
        start = max(self._tx_free_s, due_s)
        if start - due_s > self._tx_buffer_s:
            self.stats.overflow_out += 1
            return
        self._tx_free_s = start + self._byte_time(len(data))
        self._out_q.push(self._tx_free_s, data)

    def _write_os(self, data: bytes, now_s: float) -> None:
        try:
            os.write(self._master, data)
            self.stats.packets_out += 1
            self.stats.bytes_out += len(data)
        except BlockingIOError:
            self.stats.overflow_out += 1    # nobody reads the slave: the pty buffer is full
        except OSError as exc:
            self.stats.os_errors += 1
            self.stats.last_error = str(exc)

    def close(self) -> None:
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        if self.symlink_path and os.path.islink(self.symlink_path):
            os.unlink(self.symlink_path)
