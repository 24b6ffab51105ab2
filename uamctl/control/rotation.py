"""Rotation helpers on plain float tuples (scalar math beats numpy for 3-vectors in a 250 Hz loop).

Quaternions are Hamilton, (w, x, y, z), rotating body-frame vectors into the world (NED) frame,
as PX4's ``matrix::Quatf``. Euler angles are ZYX (yaw ψ, then pitch θ, then roll φ), as PX4's
``Eulerf`` and Messaoui 2023's attitude model. Angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from uamctl.control.types import QuatWxyz, Vec3

# Euler-form helpers treat |cos θ| below this as this (the gimbal-lock guard of the Euler form).
MIN_COS_PITCH = 1e-3


def quat_multiply(a: QuatWxyz, b: QuatWxyz) -> QuatWxyz:
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_conjugate(q: QuatWxyz) -> QuatWxyz:
    return (q[0], -q[1], -q[2], -q[3])


def quat_normalize(q: QuatWxyz) -> QuatWxyz:
    """Unit quaternion; a zero or non-finite input gives the identity (callers guard upstream)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    if not (n > 1e-12 and math.isfinite(n)):
        return (1.0, 0.0, 0.0, 0.0)
    return (q[0] / n, q[1] / n, q[2] / n, q[3] / n)


def norm(v: Sequence[float]) -> float:
    """Euclidean norm, the squares summed in order: for the 3- and 4-vectors of the loop, bit for
    bit ``np.linalg.norm`` of the same float64 values (its dot product sums them in order;
    ``tests/control/test_rotation.py`` checks it), at a tenth of its cost."""
    s = 0.0
    for x in v:
        s += x * x
    return math.sqrt(s)


def quat_from_axis_angle(axis: Vec3, angle_rad: float) -> QuatWxyz:
    """Rotation by ``angle_rad`` about the unit vector ``axis`` (the exponential map)."""
    s = math.sin(angle_rad / 2.0)
    return (math.cos(angle_rad / 2.0), axis[0] * s, axis[1] * s, axis[2] * s)


def quat_to_matrix(q: QuatWxyz) -> tuple[Vec3, Vec3, Vec3]:
    """Rows of R(q) (body → world) for a unit quaternion: for rotating many vectors at once."""
    w, x, y, z = q
    return (
        (1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
        (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
        (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)),
    )


def quat_rotate(q: QuatWxyz, v: Vec3) -> Vec3:
    """R(q)·v for a unit quaternion (body → world)."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 q_vec × v ; v' = v + w t + q_vec × t
    tx = 2.0 * (y * vz - z * vy)
    ty = 2.0 * (z * vx - x * vz)
    tz = 2.0 * (x * vy - y * vx)
    return (
        vx + w * tx + (y * tz - z * ty),
        vy + w * ty + (z * tx - x * tz),
        vz + w * tz + (x * ty - y * tx),
    )


def quat_rotate_inverse(q: QuatWxyz, v: Vec3) -> Vec3:
    """R(q)ᵀ·v (world → body)."""
    return quat_rotate((q[0], -q[1], -q[2], -q[3]), v)


def quat_from_euler(roll: float, pitch: float, yaw: float) -> QuatWxyz:
    cr, sr = math.cos(0.5 * roll), math.sin(0.5 * roll)
    cp, sp = math.cos(0.5 * pitch), math.sin(0.5 * pitch)
    cy, sy = math.cos(0.5 * yaw), math.sin(0.5 * yaw)
    return (
        cr * cp * cy + sr * sp * sy,
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
    )


def euler_from_quat(q: QuatWxyz) -> Vec3:
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    s = 2.0 * (w * y - z * x)
    pitch = math.asin(1.0 if s > 1.0 else -1.0 if s < -1.0 else s)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return (roll, pitch, yaw)


def quat_from_matrix_columns(bx: Vec3, by: Vec3, bz: Vec3) -> QuatWxyz:
    """Quaternion of the rotation matrix whose columns are the body axes in the world frame."""
    r00, r10, r20 = bx
    r01, r11, r21 = by
    r02, r12, r22 = bz
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = math.sqrt(tr + 1.0) * 2.0
        q = (0.25 * s, (r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s)
    elif r00 > r11 and r00 > r22:
        s = math.sqrt(1.0 + r00 - r11 - r22) * 2.0
        q = ((r21 - r12) / s, 0.25 * s, (r01 + r10) / s, (r02 + r20) / s)
    elif r11 > r22:
        s = math.sqrt(1.0 + r11 - r00 - r22) * 2.0
        q = ((r02 - r20) / s, (r01 + r10) / s, 0.25 * s, (r12 + r21) / s)
    else:
        s = math.sqrt(1.0 + r22 - r00 - r11) * 2.0
        q = ((r10 - r01) / s, (r02 + r20) / s, (r12 + r21) / s, 0.25 * s)
    if q[0] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return quat_normalize(q)


def rotation_vector(q: QuatWxyz) -> Vec3:
    """Log map: axis·angle of a unit quaternion, angle in [0, π] (shortest rotation).

    Exact (not the small-angle 2·vec(q)): the attitude laws' error is an angle in radians, so
    the papers' gains keep their meaning at large errors; no singularity anywhere (no gimbal lock).
    """
    w, x, y, z = q
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    n = math.sqrt(x * x + y * y + z * z)
    if n < 1e-9:
        return (2.0 * x, 2.0 * y, 2.0 * z)
    k = 2.0 * math.atan2(n, w) / n
    return (k * x, k * y, k * z)


def cross(a: Vec3, b: Vec3) -> Vec3:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def wrap_pi(angle: float) -> float:
    """Angle wrapped to [−π, π)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def body_rates_from_euler_rates(euler: Vec3, euler_rate: Vec3) -> Vec3:
    """ω = W(Θ)·Θ̇ for ZYX Euler angles (exact)."""
    roll, pitch, _ = euler
    dr, dp, dy = euler_rate
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    return (dr - sp * dy, cr * dp + sr * cp * dy, -sr * dp + cr * cp * dy)


def euler_rates_from_body_rates(euler: Vec3, omega: Vec3) -> Vec3:
    """Θ̇ = W(Θ)⁻¹·ω; |cos θ| is floored at ``MIN_COS_PITCH`` (the Euler form's gimbal lock)."""
    roll, pitch, _ = euler
    p, q, r = omega
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    if abs(cp) < MIN_COS_PITCH:
        cp = MIN_COS_PITCH if cp >= 0.0 else -MIN_COS_PITCH
    dy = (sr * q + cr * r) / cp
    return (p + sp * dy, cr * q - sr * r, dy)


def body_acceleration_from_euler(euler: Vec3, euler_rate: Vec3, euler_accel: Vec3) -> Vec3:
    """ω̇ = W(Θ)·Θ̈ + Ẇ(Θ, Θ̇)·Θ̇ for ZYX Euler angles (exact)."""
    roll, pitch, _ = euler
    dr, dp, dy = euler_rate
    ar, ap, ay = euler_accel
    sr, cr = math.sin(roll), math.cos(roll)
    sp, cp = math.sin(pitch), math.cos(pitch)
    return (
        ar - sp * ay - cp * dp * dy,
        cr * ap - sr * dr * dp + sr * cp * ay + cr * cp * dr * dy - sr * sp * dp * dy,
        -sr * ap - cr * dr * dp + cr * cp * ay - sr * cp * dr * dy - cr * sp * dp * dy,
    )
