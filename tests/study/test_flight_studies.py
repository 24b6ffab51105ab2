"""Flight studies (UAM-GFTSMC 2022 square/spiral, Messaoui 2023 attitude): the model-level force mapping against
MuJoCo and our independent Lagrangian model, and each study at reduced length producing every
table, metric and figure with finite values."""

from __future__ import annotations

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from sitl.physics.plant import Plant  # noqa: E402
from uamctl.model.dynamics import UamDynamics  # noqa: E402
from uamctl.model.vehicle import load_vehicle  # noqa: E402
from uamctl.study.base import StudyContext  # noqa: E402
from uamctl.study.flight_model import MujocoXi, body_torque_of  # noqa: E402

V = load_vehicle()
HOME = np.array([lk.home_rad for lk in V.arm.links])


def _plant(dt=0.0005):
    p = Plant(V, timestep_s=dt)
    p.reset(position_ned_m=(0.0, 0.0, -2.0), joint_rad=HOME)
    return p


def _random_state(rng):
    xi = np.concatenate([rng.normal(size=3), rng.uniform(-0.6, 0.6, 3), HOME + rng.uniform(-0.3, 0.3, 3)])
    xi[2] -= 3.0
    return xi, rng.normal(size=9) * 0.7


def test_state_round_trips_through_mujoco_coordinates():
    p = _plant()
    view = MujocoXi(p.model, p.data, 3)
    rng = np.random.default_rng(3)
    for _ in range(5):
        xi, xid = _random_state(rng)
        view.set_state(xi, xid)
        got, gotd = view.state()
        np.testing.assert_allclose(got, xi, atol=1e-12)
        np.testing.assert_allclose(gotd, xid, atol=1e-12)


def test_generalized_force_mapping_conserves_power():
    """τ_ξ·ξ̇ = f_q·q̇: the mapping is T⁻ᵀ of the velocity map MuJoCo uses."""
    p = _plant()
    view = MujocoXi(p.model, p.data, 3)
    rng = np.random.default_rng(5)
    for _ in range(5):
        xi, xid = _random_state(rng)
        view.set_state(xi, xid)
        tau = rng.normal(size=9) * 10.0
        f = view.generalized_to_qfrc(xi, tau)
        qv = p.data.qvel[view.dofs.qvel_index]
        assert float(f @ qv) == pytest.approx(float(tau @ xid), rel=1e-12, abs=1e-12)
    # the Euler part alone against an explicit W⁻ᵀ
    phi, theta = 0.3, -0.4
    w = np.array([[1, 0, -math.sin(theta)], [0, math.cos(phi), math.sin(phi) * math.cos(theta)],
                  [0, -math.sin(phi), math.cos(phi) * math.cos(theta)]])
    t = np.array([0.7, -1.1, 0.4])
    np.testing.assert_allclose(body_torque_of(phi, theta, t), np.linalg.solve(w.T, t), atol=1e-12)


def test_model_terms_match_the_lagrangian_model():
    """M_ξ and G(ξ) read off the SITL's MuJoCo model equal uamctl.model.dynamics' (built from the
    vehicle file, independently) to the MJCF's geometric rounding (< 0.1 % of the largest entry)."""
    p = _plant()
    view = MujocoXi(p.model, p.data, 3)
    dyn = UamDynamics.from_vehicle(V)
    rng = np.random.default_rng(7)
    for _ in range(4):
        xi, _ = _random_state(rng)
        m_xi, c_xi, g_xi = view.terms(xi, np.zeros(9))
        m_ref = dyn.mass_matrix(xi)
        g_ref = dyn.gravity_vector(xi)
        assert np.max(np.abs(m_xi - m_ref)) < 1e-3 * np.max(np.abs(m_ref))
        assert np.max(np.abs(g_xi - g_ref)) < 1e-3 * np.max(np.abs(g_ref))
        np.testing.assert_allclose(c_xi, 0.0, atol=1e-9)  # no velocity, no Coriolis or damping force


def test_attitude_stand_holds_the_attitude_against_the_arm_load():
    """On the stand with 130 g on the rear-left arm and a level reference, IBSSMC (integral action)
    holds the attitude within 1°, and its steady torque is the gravity moment about the pivot (the
    body origin) that MuJoCo's own bias gives for the loaded vehicle: the load (0.13 kg·g·0.177 m
    on roll and pitch) plus the stowed arm's offset on pitch."""
    from sitl.physics.disturbances import Disturbances, mass_at_rotor
    from uamctl.references.attitude_sinusoid import AttitudeSinusoid, AttitudeSinusoidParams
    from uamctl.study.flight_model import run_attitude_stand

    level = AttitudeSinusoid(AttitudeSinusoidParams(roll_amplitude_deg=0.0, pitch_amplitude_deg=0.0, yaw_amplitude_deg=0.0))
    pm = mass_at_rotor(V, 1, 0.13)
    r = run_attitude_stand("ibssmc", level, 4.0, point_masses=(pm,))
    assert np.max(np.abs(r.euler_rad[-100:])) < math.radians(1.0)
    loaded = Plant(V, timestep_s=0.0005, disturbances=Disturbances(point_masses=(pm,)))
    loaded.reset(position_ned_m=(0.0, 0.0, -2.0), joint_rad=HOME)
    view = MujocoXi(loaded.model, loaded.data, 3)
    xi0, _ = view.state()
    _, _, g = view.terms(xi0, np.zeros(9))
    np.testing.assert_allclose(r.torque_nm[-1, 0:2], g[3:5], atol=0.01)
    assert abs(g[3]) == pytest.approx(0.13 * 9.80665 * 0.17677669529663687, rel=0.02)


def test_gravity_compensating_force_holds_the_vehicle_still():
    """τ = G(ξ) of the independent Lagrangian model, mapped to MuJoCo's DOFs, keeps the vehicle and
    the arm still for a second (unforced, it would fall 4.9 m)."""
    p = _plant()
    view = MujocoXi(p.model, p.data, 3)
    dyn = UamDynamics.from_vehicle(V)
    xi0, _ = view.state()
    for _ in range(2000):
        xi, _ = view.state()
        view.apply(xi, dyn.gravity_vector(xi))
        p.advance(1)
    xi, xid = view.state()
    assert np.max(np.abs(xi[0:3] - xi0[0:3])) < 0.01          # m
    assert np.max(np.abs(xi[3:] - xi0[3:])) < 0.01             # rad (attitude and joints)
    assert np.max(np.abs(xid)) < 0.02


def _check_result(r, conditions, laws, n_figures):
    assert r.non_finite() == []
    assert set(r.metrics) == set(conditions)
    for cond in conditions:
        cond_laws = laws[cond] if isinstance(laws, dict) else laws
        assert set(r.metrics[cond]) == set(cond_laws)
        for law in cond_laws:
            for k, v in r.metrics[cond][law].items():
                assert not math.isnan(v), f"{cond}.{law}.{k}"
                if not k.startswith("convergence_time"):
                    assert math.isfinite(v), f"{cond}.{law}.{k} = {v}"
    assert len(r.figures) == n_figures
    for f in r.figures:
        assert f.is_file() and f.stat().st_size > 5000 and f.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for t in r.tables:
        assert t.rows


@pytest.mark.timeout(300)
@pytest.mark.parametrize("name", ["seed000-square", "seed000-spiral"])
def test_seed000_study_at_reduced_length(tmp_path, name):
    from uamctl.study.registry import get_study
    from uamctl.study.seed000 import flight_rows

    r = get_study(name).run(StudyContext(out_dir=tmp_path, duration_scale=0.02))
    conds = ("model_nominal", "model_disturbed", "flight_nominal", "flight_disturbed")
    laws = ("gftsmc", "ftsmc", "ftsmc_alpha", "smc")
    # the flight level adds the path's own tuned gain set (uamctl/data/position_gains_seed000_PATH_tuned.toml)
    tuned = ("gftsmc_tuned", "ftsmc_tuned")
    assert tuple(flight_rows(name.split("-")[1])) == laws + tuned
    _check_result(r, conds, {c: laws + tuned if c.startswith("flight") else laws for c in conds}, 12)
    assert len(r.tables) == 3
    for level in ("model", "flight"):
        for law in laws:
            m = r.metrics[f"{level}_disturbed"][law]
            assert m["robustness_deviation"] >= 0.0
            # the experiment starts 0.5 m off the path on every axis: the input reacts to it
            n = r.metrics[f"{level}_nominal"][law]
            assert n["peak_input_net"] > 1.0 and n["peak_input_horizontal"] <= n["peak_input_net"]
        # at model level τ_z carries the weight (≈ 21.7 N); without it the vertical peak is far smaller
        if level == "model":
            assert r.metrics["model_nominal"]["gftsmc"]["peak_input_z"] > 15.0
            assert r.metrics["model_nominal"]["gftsmc"]["peak_input_vertical_net"] < 15.0
    # Yu & Man's surface (α e) changes FTSMC's response: the two FTSMC rows are different laws
    assert r.metrics["model_nominal"]["ftsmc_alpha"]["iae_x"] != r.metrics["model_nominal"]["ftsmc"]["iae_x"]
    # 0.5 s of the run: the initial 0.5 m error is still being removed (no law converges in 0.5 s)
    assert r.metrics["model_nominal"]["gftsmc"]["steady_error_max"] > 0.05
    assert math.isinf(r.metrics["model_nominal"]["gftsmc"]["convergence_time_s"])


@pytest.mark.timeout(300)
def test_seed001_study_at_reduced_length(tmp_path, monkeypatch):
    from uamctl.study import seed001
    from uamctl.study.registry import get_study

    # two laws per row set and no ϖ rows keep this short; the full study runs every row
    monkeypatch.setattr(seed001, "PAPER_ROWS", seed001.PAPER_ROWS[:2])
    monkeypatch.setattr(seed001, "PRODUCT_ROWS", seed001.PRODUCT_ROWS[:2])
    monkeypatch.setattr(seed001, "VARPI_ROWS", ())
    r = get_study("seed001-attitude").run(StudyContext(out_dir=tmp_path, duration_scale=0.02, make_figures=False))
    keys = ("iohtc.paper", "ibssmc.paper", "iohtc.product", "ibssmc.product")
    _check_result(r, ("flight_load130g", "model_stand_load130g", "gimbal_stand_load130g"), keys, 0)
    for cond in ("flight_load130g", "model_stand_load130g", "gimbal_stand_load130g"):
        m = r.metrics[cond]
        for k in keys:
            assert m[k]["max_abs_error_roll_rad"] < math.radians(10.0)
            assert m[k]["iadu_roll"] > 0.0
            assert m[k]["n_seeds"] == 1.0
        assert all(m[b][f"rpd_iadu_{a}_percent"] == 0.0 for a in ("roll", "pitch", "yaw") for b in keys[1::2])
    assert all(r.metrics["flight_load130g"][k]["airborne"] == 1.0 for k in keys)
    g = r.metrics["gimbal_stand_load130g"]
    # the paper reconstruction's limit cycle through PX4's rate loop (the reason for the product's chord)
    assert g["iohtc.paper"]["rate_std_roll_rad_s"] > 1.5 * g["iohtc.product"]["rate_std_roll_rad_s"]
    assert 3.0 < g["iohtc.paper"]["rate_peak_roll_hz"] < 7.0
    assert r.tables[0].rows[0][0] == "paper reconstruction"
    assert len(r.tables) == 5
