"""PX4's hover-thrust estimator (``mc_hover_thrust_estimator/zero_order_hover_thrust_ekf.cpp``).

One-state Kalman filter on the hover thrust Th with the measurement model
``a_up = g·T_up/Th − g`` (T_up: vertical component of the normalized thrust setpoint, a_up the
estimated vertical acceleration, up positive). State variance grows by HTE_HT_NOISE²·dt²; the
innovation is gated at HTE_ACC_GATE σ; the acceleration noise variance is learned from the
residuals (time constant 2 s, clamped 1..400). Fusion only while airborne with |v_z| <
HTE_VZ_THR and |v_xy| < HTE_VXY_THR. Valid when the variance < 0.001 and the test ratio < 1,
held for 2 s (``_valid_hysteresis``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.px4.mathlib import Hysteresis
from sitl.px4.params import ParamStore

G = 9.80665
_NOISE_LEARNING_TIME_CONSTANT_S = 2.0


@dataclass(frozen=True, slots=True)
class HteParams:
    hover_default: float
    process_noise: float
    acc_gate: float
    err_init: float
    vxy_thr: float
    vz_thr: float

    @staticmethod
    def from_params(params: ParamStore) -> HteParams:
        f = params.get_float
        return HteParams(f("MPC_THR_HOVER"), f("HTE_HT_NOISE"), f("HTE_ACC_GATE"), f("HTE_HT_ERR_INIT"), f("HTE_VXY_THR"), f("HTE_VZ_THR"))


class HoverThrustEstimator:
    __slots__ = ("_acc_var", "_res_lpf", "_valid", "hover_thrust", "p", "state_var", "test_ratio")

    def __init__(self, p: HteParams) -> None:
        self.p = p
        self._valid = Hysteresis(False, time_from_false_s=2.0)
        self.reset()

    def reset(self) -> None:
        self.hover_thrust = self.p.hover_default
        self.state_var = self.p.err_init * self.p.err_init
        self._acc_var = 5.0
        self._res_lpf = 0.0
        self.test_ratio = 0.0

    def update(self, now_s: float, dt_s: float, airborne: bool, acc_up_m_s2: float, thrust_up: float,
               v_xy_m_s: float, v_z_m_s: float) -> None:
        p = self.p
        if not airborne:
            self.reset()
            self._valid.force(False, now_s)
            return
        self.state_var += p.process_noise * p.process_noise * dt_s * dt_s
        if abs(v_z_m_s) < p.vz_thr and v_xy_m_s < p.vxy_thr and math.isfinite(acc_up_m_s2) and thrust_up > 0.0:
            th = self.hover_thrust
            h = -G * thrust_up / (th * th)
            r = self._acc_var
            innov_var = max(h * self.state_var * h + r, r)
            innov = acc_up_m_s2 - (G * thrust_up / th - G)
            k = self.state_var * h / innov_var
            self.test_ratio = innov * innov / (p.acc_gate * p.acc_gate * innov_var)
            residual = innov
            if self.test_ratio < 1.0:
                self.hover_thrust = min(max(th + k * innov, 0.1), 0.9)
                self.state_var = min(max((1.0 - k * h) * self.state_var, 1e-10), 1.0)
                residual = acc_up_m_s2 - (G * thrust_up / self.hover_thrust - G)
            alpha = dt_s / (_NOISE_LEARNING_TIME_CONSTANT_S + dt_s)
            self._res_lpf += alpha * (residual - self._res_lpf)
            rnb = residual - self._res_lpf
            self._acc_var = min(max((1.0 - alpha) * self._acc_var + alpha * (rnb * rnb + h * self.state_var * h), 1.0), 400.0)
        self._valid.set_state_and_update(self.state_var < 0.001 and self.test_ratio < 1.0, now_s)

    @property
    def valid(self) -> bool:
        return self._valid.state
