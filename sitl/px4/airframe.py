"""The PX4 airframe of a uamctl vehicle: what an airframe script would ``param set-default``.

PX4's quad-X airframes declare the rotor geometry for the control allocator (CA_ROTORn_PX/PY,
KM with the spin direction: > 0 counter-clockwise, CT the max thrust). Here it is derived from
the vehicle file (one source of truth): rotor positions in PX4 motor order, km = ±kQ/kT.
The allocator normalizes the yaw column, so only km's sign and ratio between rotors matter.
"""

from __future__ import annotations

from uamctl.model.vehicle import Vehicle


def airframe_defaults(vehicle: Vehicle) -> dict[str, float | int]:
    r = vehicle.rotors
    out: dict[str, float | int] = {"CA_ROTOR_COUNT": 4, "MAV_TYPE": 2}
    for i, ((x, y, _z), spin) in enumerate(zip(r.positions_frd_m(), r.spin_directions(), strict=True)):
        out[f"CA_ROTOR{i}_PX"] = x
        out[f"CA_ROTOR{i}_PY"] = y
        out[f"CA_ROTOR{i}_KM"] = spin * r.drag_torque_ratio_m
        out[f"CA_ROTOR{i}_CT"] = r.max_thrust_n
    return out
