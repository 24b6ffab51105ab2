"""A scripted PX4 peer for protocol-pair tests: pymavlink's generated codec on the other side."""

from __future__ import annotations

from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from uamctl.mavlink.codec import MavCodec


@dataclass
class FakePx4:
    codec: MavCodec = field(default_factory=lambda: MavCodec(1, 1))
    custom_mode: int = 0
    armed: bool = False
    system_status: int = mavlink.MAV_STATE_STANDBY
    # command id -> list of results to answer successive transmissions with (None = stay silent)
    script: dict[int, list] = field(default_factory=dict)
    received: list = field(default_factory=list)
    boot_offset_s: float = 100.0  # PX4 clock = our clock + this

    def heartbeat(self) -> bytes:
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        return self.codec.encode(self.codec._mav.heartbeat_encode(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4, base, self.custom_mode, self.system_status))

    def encode(self, name: str, *args) -> bytes:
        return self.codec.encode(getattr(self.codec._mav, f"{name}_encode")(*args))

    def feed(self, frames: list[bytes], now_s: float) -> list[bytes]:
        """Take the client's frames; return this PX4's replies."""
        out = []
        for frame in frames:
            for msg in self.codec.decode(frame):
                self.received.append(msg)
                if msg.get_type() == "COMMAND_LONG":
                    results = self.script.get(msg.command, [0])
                    result = results.pop(0) if len(results) > 1 else results[0]
                    if isinstance(result, tuple):  # (result, statustext before the ack)
                        result, text = result
                        out += self.statustext(text)
                    if result is not None:
                        out.append(self.encode("command_ack", msg.command, result, 0, 0,
                                               msg.get_srcSystem(), msg.get_srcComponent()))
                elif msg.get_type() == "TIMESYNC" and msg.tc1 == 0:
                    out.append(self.encode("timesync", int((now_s + self.boot_offset_s) * 1e9), msg.ts1))
        return out

    def statustext(self, text: str, severity: int = mavlink.MAV_SEVERITY_CRITICAL) -> list[bytes]:
        """PX4 splits texts over 50 bytes into chunks sharing a nonzero id."""
        raw = text.encode()
        if len(raw) <= 50:
            return [self.encode("statustext", severity, raw, 0, 0)]
        chunks = [raw[i:i + 50] for i in range(0, len(raw), 50)]
        return [self.encode("statustext", severity, c, 7, k) for k, c in enumerate(chunks)]

    def of_type(self, name: str) -> list:
        return [m for m in self.received if m.get_type() == name]
