"""UDP link with PX4 SITL's port convention (``ROMFS/px4fmu_common/init.d-posix/px4-rc.mavlink``).

PX4 SITL instance 0 binds local UDP 14580 and sends the API (Onboard) link to 127.0.0.1:14540
(MAVSDK's ``udpin://0.0.0.0:14540``), and binds 18570 for the GCS link to 14550 (QGC). Until a
packet arrives PX4 sends to the configured remote; the first packet's source address then becomes
the remote (``Mavlink::handle_message`` / ``find_broadcast_address`` logic for ``-o``), so a client
on another port still gets answers.
"""

from __future__ import annotations

import errno
import socket

from sitl.links.base import Link
from sitl.links.faults import LinkFaults

PX4_SITL_API = (14580, 14540)   # (local, remote)
PX4_SITL_GCS = (18570, 14550)
MAX_DATAGRAM = 65535


class UdpLink(Link):
    def __init__(
        self,
        name: str,
        local_port: int,
        remote_port: int,
        *,
        host: str = "127.0.0.1",
        remote_host: str = "127.0.0.1",
        learn_remote: bool = True,
        faults_in: LinkFaults | None = None,
        faults_out: LinkFaults | None = None,
    ) -> None:
        super().__init__(name, faults_in, faults_out)
        if not (0 <= local_port <= 65535 and 0 < remote_port <= 65535):
            raise ValueError(f"UDP ports must be 0..65535 (local) and 1..65535 (remote), got {local_port}, {remote_port}")
        # No SO_REUSEADDR: on Linux it lets two UDP sockets share a port, so a second SITL on
        # the same ports would silently split the traffic instead of failing to start.
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self._sock.bind((host, local_port))
        except OSError as exc:
            self._sock.close()
            raise OSError(exc.errno, f"{name} link: cannot bind UDP {host}:{local_port}: {exc.strerror}") from exc
        self._sock.setblocking(False)
        self.local_address = self._sock.getsockname()
        self.remote: tuple[str, int] = (remote_host, remote_port)
        self._learn = learn_remote
        self.remote_learned = False

    def describe(self) -> str:
        return f"{self.name}: udp {self.local_address[0]}:{self.local_address[1]} -> {self.remote[0]}:{self.remote[1]}"

    def _read_os(self, now_s: float) -> list[bytes]:
        out: list[bytes] = []
        while True:
            try:
                data, addr = self._sock.recvfrom(MAX_DATAGRAM)
            except BlockingIOError:
                return out
            except OSError as exc:
                # ECONNREFUSED after sending to a closed port (ICMP): normal while no client listens.
                if exc.errno not in (errno.ECONNREFUSED, errno.EAGAIN):
                    self.stats.os_errors += 1
                    self.stats.last_error = str(exc)
                return out
            if self._learn and not self.remote_learned:
                self.remote = (addr[0], addr[1])
                self.remote_learned = True
            out.append(data)

    def _write_os(self, data: bytes, now_s: float) -> None:
        try:
            self._sock.sendto(data, self.remote)
            self.stats.packets_out += 1
            self.stats.bytes_out += len(data)
        except OSError as exc:
            if exc.errno not in (errno.ECONNREFUSED, errno.EAGAIN, errno.ENOBUFS):
                self.stats.os_errors += 1
                self.stats.last_error = str(exc)

    def fileno(self) -> int:
        return self._sock.fileno()

    def close(self) -> None:
        self._sock.close()
