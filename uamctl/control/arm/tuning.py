"""Offline gain tuning of an arm law on the arm model (seed 004's procedure, with CMA-ES).

Seed 004 tunes its gains with a genetic algorithm minimising a weighted tracking-error fitness.
Here the search is CMA-ES (``cma``, an evolution strategy: population-based and derivative-free
like a GA, but it adapts its own step sizes, so it needs no crossover/mutation tuning of its own)
over the logarithms of the chosen gains (they are all positive and span decades), on a
closed-loop simulation of the law on :class:`uamctl.model.arm_plant.ServoArm`:

    J = Σ_joints (w_iae · IAE + w_itae · ITAE) + w_iadu · Σ_joints IADU

(control-spec §5; the IADU term keeps the optimiser from buying accuracy with chattering). A run
that leaves the joint limits or goes non-finite scores ``1e6``. Deterministic for a given seed.
Laptop-side only: ``cma`` is in the ``sim`` extra and imported inside :func:`tune_arm_law`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from uamctl.config.schema import ConfigError
from uamctl.control.arm.registry import ARM_LAWS, make_arm_law
from uamctl.control.arm.types import JointLaw, JointReference, JointState
from uamctl.model.arm_plant import ServoArm
from uamctl.references.lspb import Lspb

F64 = NDArray[np.float64]
Disturbance = Callable[[float], F64]
FAILED_FITNESS = 1e6


@dataclass(frozen=True, slots=True)
class ClosedLoopRun:
    t_s: F64
    error_rad: F64
    torque_nm: F64
    sliding_variable: F64
    finite: bool


def simulate_closed_loop(
    law: JointLaw,
    plant: ServoArm,
    trajectory: Lspb,
    duration_s: float,
    dt_s: float = 0.005,
    disturbance: Disturbance | None = None,
    measure: Callable[[F64], F64] | None = None,
    estimator: Any = None,
) -> ClosedLoopRun:
    """Sampled-data loop: the law sees (measured) state at each sample, its torque is held over
    ``dt_s`` on the RK4-integrated plant. The error is recorded at the sample, before the input."""
    n = plant.n_joints
    q, v = np.zeros(n), np.zeros(n)
    steps = int(round(duration_s / dt_s))
    ts, es, us, ss = np.empty(steps), np.empty((steps, n)), np.empty((steps, n)), np.empty((steps, n))
    law.reset()
    finite = True
    for k in range(steps):
        t = k * dt_s
        r = trajectory(t)
        q_meas = q if measure is None else measure(q)
        v_meas = v if estimator is None else estimator.update(q_meas, dt_s).velocity
        cmd = law.update(JointState(q_meas, v_meas), JointReference(r.position_rad, r.velocity_rad_s, r.acceleration_rad_s2), dt_s)
        ts[k], es[k], us[k] = t, r.position_rad - q, cmd.torque_nm
        ss[k] = law.status().sliding_variable if law.status().sliding_variable.shape == (n,) else 0.0
        d = disturbance(t) if disturbance is not None else 0.0
        q, v = plant.step(q, v, cmd.torque_nm, dt_s, d)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            finite = False
            ts, es, us, ss = ts[: k + 1], es[: k + 1], us[: k + 1], ss[: k + 1]
            break
    return ClosedLoopRun(ts, es, us, ss, finite)


@dataclass(frozen=True, slots=True, kw_only=True)
class FitnessWeights:
    iae: float = 1.0
    itae: float = 1.0
    iadu: float = 1e-4


def fitness(run: ClosedLoopRun, weights: FitnessWeights, limit_rad: float = math.pi) -> float:
    if not run.finite or run.t_s.size < 2 or np.abs(run.error_rad).max() > limit_rad:
        return FAILED_FITNESS
    t, e = run.t_s, np.abs(run.error_rad)
    dt = np.diff(t)
    iae = np.sum(0.5 * (e[1:] + e[:-1]) * dt[:, None])
    itae = np.sum(0.5 * (t[1:, None] * e[1:] + t[:-1, None] * e[:-1]) * dt[:, None])
    iadu = np.abs(np.diff(run.torque_nm, axis=0)).sum()
    return float(weights.iae * iae + weights.itae * itae + weights.iadu * iadu)


@dataclass(frozen=True, slots=True)
class TuningResult:
    law: str
    gains: Mapping[str, float]
    fitness: float
    initial_fitness: float
    evaluations: int


def tune_arm_law(
    law_name: str,
    model: ServoArm,
    plant: ServoArm,
    trajectory: Lspb,
    parameters: Sequence[str],
    *,
    duration_s: float,
    disturbance: Disturbance | None = None,
    weights: FitnessWeights | None = None,
    max_evaluations: int = 200,
    population: int = 8,
    sigma_log: float = 0.5,
    seed: int = 1,
    base_gains: Mapping[str, Any] | None = None,
) -> TuningResult:
    """CMA-ES over ``log(parameters)`` of ``law_name``'s gains, starting from its defaults (or
    ``base_gains``). ``model`` is what the law uses, ``plant`` what it controls (they may differ)."""
    import cma

    try:
        _law_cls, gains_cls = ARM_LAWS[law_name]
    except KeyError:
        raise ConfigError(f"arm law {law_name!r} is unknown; choose one of {', '.join(ARM_LAWS)}") from None
    fields = {f.name: f for f in dataclasses.fields(gains_cls)}
    start_gains = make_arm_law(law_name, model, base_gains).gains  # type: ignore[attr-defined]
    x0 = []
    for p in parameters:
        if p not in fields or not isinstance(getattr(start_gains, p), float) or getattr(start_gains, p) <= 0.0:
            raise ConfigError(f"{law_name}.{p}: not a positive float gain that can be tuned")
        x0.append(math.log(getattr(start_gains, p)))
    w = weights or FitnessWeights()
    base = dict(base_gains or {})

    def gains_of(x: Sequence[float]) -> dict[str, Any]:
        g = dict(base)
        for p, xi in zip(parameters, x, strict=True):
            meta = fields[p].metadata
            val = math.exp(float(xi))
            lo, hi = meta.get("lo"), meta.get("hi")
            g[p] = min(max(val, lo if lo is not None else val), hi if hi is not None else val)
        return g

    def evaluate(x: Sequence[float]) -> float:
        try:
            law = make_arm_law(law_name, model, gains_of(x))
        except ConfigError:
            return FAILED_FITNESS
        return fitness(simulate_closed_loop(law, plant, trajectory, duration_s, disturbance=disturbance), w)

    initial = evaluate(x0)
    es = cma.CMAEvolutionStrategy(x0, sigma_log, {"popsize": population, "seed": seed, "maxfevals": max_evaluations, "verbose": -9})
    best_x, best_f = list(x0), initial
    while not es.stop():
        xs = es.ask()
        fs = [evaluate(x) for x in xs]
        es.tell(xs, fs)
        i = int(np.argmin(fs))
        if fs[i] < best_f:
            best_f, best_x = fs[i], list(xs[i])
    g = gains_of(best_x)
    return TuningResult(law_name, {p: g[p] for p in parameters}, best_f, initial, int(es.result.evaluations))
