"""Links: UDP port learning, pty throttled to the UART byte rate, seeded faults."""

from __future__ import annotations

import math
import os
import socket
import termios
import tty

import pytest

from sitl.links import LinkFaultConfig, LinkFaults, PtySerialLink, UdpLink


def _free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _recv_all(sock, n_expected, timeout=1.0):
    sock.settimeout(timeout)
    out = []
    try:
        while len(out) < n_expected:
            out.append(sock.recvfrom(65535))
    except TimeoutError:
        pass
    return out


def test_udp_sends_to_default_remote_then_learns_source():
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    default_port = client.getsockname()[1]
    link = UdpLink("api", 0, default_port)
    try:
        link.send([b"hello"], 0.0)
        (data, addr), = _recv_all(client, 1)
        assert data == b"hello" and addr[1] == link.local_address[1]
        other = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        other.bind(("127.0.0.1", 0))
        other.sendto(b"from-other", link.local_address)
        got = []
        for _ in range(100):
            got += link.receive(0.01)
            if got:
                break
            os.sched_yield()
        assert got == [b"from-other"] and link.remote == other.getsockname()
        link.send([b"reply"], 0.02)
        (data, _), = _recv_all(other, 1)
        assert data == b"reply"
        other.close()
    finally:
        link.close()
        client.close()


def test_udp_bind_error_is_clear():
    a = UdpLink("api", 0, 9)
    try:
        with pytest.raises(OSError, match="cannot bind UDP"):
            UdpLink("api2", a.local_address[1], 9)    # a second SITL on the same port fails
        busy = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        busy.bind(("127.0.0.1", 0))
        port = busy.getsockname()[1]
        with pytest.raises(OSError, match=f"api link: cannot bind UDP 127.0.0.1:{port}"):
            UdpLink("api", port, 9)
        busy.close()
    finally:
        a.close()


def _open_slave(path):
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(fd, termios.TCSANOW)
    return fd


def _read_avail(fd):
    out = b""
    while True:
        try:
            chunk = os.read(fd, 65536)
        except BlockingIOError:
            return out
        if not chunk:
            return out
        out += chunk


@pytest.mark.parametrize("baud", [921600, 57600])
def test_pty_tx_throttled_to_byte_rate(tmp_path, baud):
    link = PtySerialLink("ser", baud, symlink_path=str(tmp_path / "ttySITL"), tx_buffer_s=10.0)
    fd = _open_slave(str(tmp_path / "ttySITL"))
    try:
        frame = bytes(range(100))
        link.send([frame] * 10, 0.0)            # 1000 bytes
        byte_s = 10.0 / baud
        # After 5 frames' airtime exactly 5 frames are out (frames leave when their last byte has).
        link.service(500 * byte_s + 1e-9)
        assert len(_read_avail(fd)) == 500
        link.service(999 * byte_s)
        assert len(_read_avail(fd)) == 400
        link.service(1000 * byte_s + 1e-9)
        assert _read_avail(fd) == frame
        assert link.budget_b_s == baud / 20
    finally:
        os.close(fd)
        link.close()
    assert not os.path.lexists(tmp_path / "ttySITL")


def test_pty_rx_throttled_and_overflow_dropped(tmp_path):
    link = PtySerialLink("ser", 57600, tx_buffer_s=0.01)
    fd = _open_slave(link.device)
    try:
        os.write(fd, b"x" * 576)                 # 0.1 s of airtime at 57600 8N1
        for _ in range(100):
            if link.receive(0.0):
                pytest.fail("bytes delivered before their airtime")
            if link._in_q.next_due() < math.inf:
                break
            os.sched_yield()
        assert link.receive(0.0999) == []
        assert link.receive(0.1001) == [b"x" * 576]
        # TX: a 10 ms buffer at 5760 B/s holds ~57 bytes of backlog; the rest is dropped and counted.
        link.send([b"y" * 50] * 10, 1.0)
        assert link.stats.overflow_out == 8
    finally:
        os.close(fd)
        link.close()


def test_fault_loss_latency_cut_seeded():
    f = LinkFaults(LinkFaultConfig(latency_s=0.05, jitter_s=0.01, loss=0.2), seed=7)
    times = [f.delivery_time(i * 0.01, keep_order=False) for i in range(1000)]
    lost = sum(t is None for t in times)
    assert 150 < lost < 250
    assert all(0.05 <= t - i * 0.01 <= 0.06 for i, t in enumerate(times) if t is not None)
    again = LinkFaults(LinkFaultConfig(latency_s=0.05, jitter_s=0.01, loss=0.2), seed=7)
    assert times == [again.delivery_time(i * 0.01, keep_order=False) for i in range(1000)]
    c = LinkFaults()
    c.cut(1.0, 2.0)
    c.cut(5.0)                                   # for good
    assert [c.delivery_time(t, True) is None for t in (0.5, 1.0, 2.9, 3.0, 4.9, 5.0, 100.0)] == [
        False, True, True, False, False, True, True]
    with pytest.raises(ValueError, match="loss must be within 0..1"):
        LinkFaultConfig(loss=1.5)


def test_udp_link_with_latency_delays_delivery():
    client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    client.bind(("127.0.0.1", 0))
    link = UdpLink("api", 0, client.getsockname()[1], faults_out=LinkFaults(LinkFaultConfig(latency_s=0.1)))
    try:
        link.send([b"late"], 0.0)
        link.service(0.05)
        client.settimeout(0.05)
        with pytest.raises(TimeoutError):
            client.recvfrom(100)
        assert link.next_deadline() == pytest.approx(0.1)
        link.service(0.1)
        assert client.recvfrom(100)[0] == b"late"
    finally:
        link.close()
        client.close()


def test_a_packet_read_while_catching_up_is_not_delivered_before_it_arrived():
    """Paced to the wall clock, the SITL services its links at the ticks it simulates, which run
    late while it catches up: a datagram read then arrived at the wall clock's SITL time and must
    not be handed to PX4 at an earlier tick (PX4's receipt stamp before the companion sent it:
    the negative latencies `replay --with` showed on real-time SITL flights)."""
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", 0))
    link = UdpLink("api", 0, peer.getsockname()[1])
    wall = [1.010]   # the SITL is 10 ms behind: simulating t = 1.000 at wall-clock SITL time 1.010
    link.wall_clock_s = lambda: wall[0]
    try:
        peer.sendto(b"setpoint", link.local_address)
        got: list[bytes] = []
        for _ in range(100):   # the catch-up's ticks before the arrival: read, not delivered
            got += link.receive(1.000)
            if link.stats.packets_in:
                break
            os.sched_yield()
        assert link.stats.packets_in == 1 and got == []
        assert link.receive(1.008) == []
        assert link.next_deadline() == pytest.approx(1.010)
        assert link.receive(1.012) == [b"setpoint"]   # the first tick at or after its arrival
        link.wall_clock_s = None                       # lockstep: the tick's own time
        peer.sendto(b"next", link.local_address)
        for _ in range(100):
            got = link.receive(1.016)
            if got:
                break
            os.sched_yield()
        assert got == [b"next"]
    finally:
        link.close()
        peer.close()
