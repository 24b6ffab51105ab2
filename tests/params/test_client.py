"""ParamClient against the in-memory PX4-like server, time advanced by hand."""

from __future__ import annotations

import math
import struct

import pytest
from fake_px4_params import FakePx4Params

from uamctl.mavlink.codec import MavCodec, message_class
from uamctl.params.client import (
    ListFinished,
    ParamClient,
    ParamClientConfig,
    ReadFinished,
    SetFinished,
    decode_param_value,
    int32_is_sendable,
)
from uamctl.params.px4_metadata import ParamType, all_params


def _pump(client: ParamClient, server: FakePx4Params, now: float, lose: bool = False) -> list:
    """Move bytes both ways until quiet; ``lose`` drops everything the client sends."""
    events = []
    for _ in range(20):
        out = client.data_to_send()
        if not out:
            break
        for f in out:
            if not lose:
                server.receive(f)
        for f in server.take():
            client.receive_data(f, now)
        events += client.events()
    return events + client.events()


_SEEN: list = []


def _run(client: ParamClient, server: FakePx4Params, until: type, t0: float = 0.0, lose_until: float = -1.0):
    now = t0
    _SEEN.clear()
    for _ in range(200):
        evs = _pump(client, server, now, lose=now < lose_until)
        _SEEN.extend(evs)
        done = [e for e in evs if isinstance(e, until)]
        if done:
            return done[0], now
        now = client.next_deadline()
        assert math.isfinite(now)
        client.handle_timer(now)
    raise AssertionError("never finished")


def test_list_download_with_hash_check_and_bytewise_ints() -> None:
    server = FakePx4Params()
    client = ParamClient(ParamClientConfig(), now_s=0.0)
    client.request_list(0.0)
    done, _ = _run(client, server, ListFinished)
    assert done.ok and len(done.params) == len(all_params())
    assert done.hash_check == server.hash()
    assert done.hash_ok is True
    assert "_HASH_CHECK" not in done.params
    assert done.params["MAV_1_MODE"].value == 2 and done.params["MAV_1_MODE"].type is ParamType.INT32
    assert done.params["SER_TEL2_BAUD"].value == 921600
    assert done.params["COM_OF_LOSS_T"].value == pytest.approx(1.0)


def test_list_recovers_lost_values_by_index() -> None:
    server = FakePx4Params()
    server.drop_list_indices = {0, 5, 77, len(server.names) - 1}
    client = ParamClient(ParamClientConfig(timeout_s=0.5), now_s=0.0)
    client.request_list(0.0)
    done, t = _run(client, server, ListFinished)
    assert done.ok and len(done.params) == len(server.names)
    assert server.lists_seen == 1          # the gaps were read by index, not by a second list
    assert t == pytest.approx(0.5)


def test_set_verifies_echo_and_retries_a_lost_echo() -> None:
    server = FakePx4Params()
    server.drop_next_echo = {"MPC_THR_HOVER"}
    client = ParamClient(ParamClientConfig(timeout_s=0.25), now_s=0.0)
    client.set("MPC_THR_HOVER", 0.36, ParamType.REAL32, 0.0)
    done, t = _run(client, server, SetFinished)
    assert done.ok and done.attempts == 2 and t == pytest.approx(0.25)
    assert done.echoed.value == pytest.approx(0.36, abs=1e-7)
    assert server.sets_seen == ["MPC_THR_HOVER", "MPC_THR_HOVER"]


def test_set_int32_goes_bytewise() -> None:
    server = FakePx4Params()
    client = ParamClient(now_s=0.0)
    client.set("MAV_1_CONFIG", 102, ParamType.INT32, 0.0)
    done, _ = _run(client, server, SetFinished)
    assert done.ok and server.params["MAV_1_CONFIG"] == (102, ParamType.INT32)


def test_set_refused_by_vehicle_reports_what_it_kept() -> None:
    server = FakePx4Params()
    server.clamp = {"COM_OF_LOSS_T": 1.0}
    client = ParamClient(ParamClientConfig(timeout_s=0.1, retries=2), now_s=0.0)
    client.set("COM_OF_LOSS_T", 0.5, ParamType.REAL32, 0.0)
    done, t = _run(client, server, SetFinished)
    assert not done.ok and "kept 1.0 instead of 0.5" in done.error
    assert done.attempts == 3 and t == pytest.approx(0.3)


def test_type_mismatch_fails_with_px4_statustext() -> None:
    server = FakePx4Params()
    client = ParamClient(ParamClientConfig(timeout_s=0.1, retries=1), now_s=0.0)
    client.set("MAV_1_CONFIG", 102.0, ParamType.REAL32, 0.0)
    done, _ = _run(client, server, SetFinished)
    assert not done.ok and "no echo after 2 PARAM_SET" in done.error and "types mismatch" in done.error


def test_timeouts_when_vehicle_is_silent() -> None:
    server = FakePx4Params()
    client = ParamClient(ParamClientConfig(timeout_s=0.2, retries=3), now_s=0.0)
    client.read("MPC_THR_HOVER", 0.0)
    done, t = _run(client, server, ReadFinished, lose_until=100.0)
    assert not done.ok and "no answer after 4 requests" in done.error
    assert t == pytest.approx(0.8)


def test_read_after_loss_recovers_and_queue_runs_in_order() -> None:
    server = FakePx4Params()
    client = ParamClient(ParamClientConfig(timeout_s=0.2), now_s=0.0)
    client.read("MPC_THR_HOVER", 0.0)
    client.set("MPC_THR_HOVER", 0.4, ParamType.REAL32, 0.0)
    second, t = _run(client, server, SetFinished, lose_until=0.3)
    first = [e for e in _SEEN if isinstance(e, ReadFinished)][0]
    assert first.ok and first.param.value == pytest.approx(0.5)
    assert second.ok and t == pytest.approx(0.4)
    assert _SEEN.index(first) < _SEEN.index(second)


def test_messages_from_other_components_are_ignored() -> None:
    client = ParamClient(now_s=0.0)
    client.read("MPC_THR_HOVER", 0.0)
    other = MavCodec(1, 154)
    client.receive_data(other.encode(message_class("PARAM_VALUE")(b"MPC_THR_HOVER", 0.9, 9, 1, 0)), 0.01)
    assert not [e for e in client.events() if isinstance(e, ReadFinished)]


def test_bytewise_decode_keeps_nan_patterns_and_refuses_to_send_them() -> None:
    codec, rx = MavCodec(1, 1), MavCodec(2, 2)
    # 0x7FC00001 is a quiet NaN as float32: must decode to the same int32
    value = 0x7FC00001
    f = struct.unpack("<f", struct.pack("<i", value))[0]
    msg = rx.decode(codec.encode(message_class("PARAM_VALUE")(b"X", f, 6, 1, 0)))[0]
    assert decode_param_value(msg) == (value, 6)
    assert int32_is_sendable(0x7FC00001) and int32_is_sendable(102) and int32_is_sendable(-1)
    assert not int32_is_sendable(0x7F800001)
    client = ParamClient(now_s=0.0)
    with pytest.raises(ValueError, match="signaling-NaN"):
        client.set("X", 0x7F800001, ParamType.INT32, 0.0)
    with pytest.raises(ValueError, match="finite"):
        client.set("X", math.nan, ParamType.REAL32, 0.0)
