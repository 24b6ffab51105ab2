"""The arm studies (Mobman-NTSMC, González-Rodríguez 2022 and Barghandan 2023) at reduced length, and the fixed-base MuJoCo arm they run on."""

import json
import math

import numpy as np
import pytest

from uamctl.control.arm.gain_validation import validate_smc_gains
from uamctl.model.arm_plant import ServoArm
from uamctl.model.kinematics import ArmGeometry
from uamctl.model.vehicle import load_vehicle
from uamctl.study.arm_common import MujocoArm
from uamctl.study.arm_seed002 import arm_rating
from uamctl.study.base import StudyContext
from uamctl.study.paper import SEED002_TABLE2, SEED003_TABLE3
from uamctl.study.registry import get_study
from uamctl.study.report import write_report

VEHICLE = load_vehicle()
ARM = ServoArm.from_vehicle(VEHICLE)


@pytest.mark.parametrize(("payload_kg", "scale"), [(0.0, 1.0), (0.1, 1.0), (0.0, 1.4), (0.12, 0.6)])
def test_mujoco_arm_holds_still_under_the_models_gravity_torque(payload_kg, scale):
    """MuJoCo's own dynamics vs the closed-form model: the model's static torque for the scaled,
    loaded arm holds the MuJoCo arm still (payload merged at the TCP, masses scaled)."""
    model = ARM.scaled(scale).with_payload(payload_kg)
    plant = MujocoArm(VEHICLE, mass_scale=scale, payload_kg=payload_kg)
    q = np.array([0.4, 1.2, -0.7])
    plant.reset(q)
    u = model.dynamics.gravity_vector(q)
    for _ in range(40):
        plant.advance(u, np.zeros(3), 0.005)
    assert np.abs(plant.q - q).max() < 2e-4  # rad after 0.2 s
    # and a 10 % wrong torque does move it (the test can fail)
    plant.reset(q)
    for _ in range(40):
        plant.advance(0.9 * u, np.zeros(3), 0.005)
    assert np.abs(plant.q - q).max() > 1e-3


def test_mujoco_arm_matches_the_model_acceleration():
    plant = MujocoArm(VEHICLE)
    q = np.array([0.2, 0.9, -0.4])
    plant.reset(q)
    u = np.array([0.1, -0.2, 0.15])
    import mujoco

    qd = np.array([0.5, -0.3, 0.8])
    plant.data.qvel[plant._dadr] = qd
    plant.data.ctrl[plant._act] = u / plant.torque_per_volt_nm_v
    mujoco.mj_forward(plant.model, plant.data)  # MuJoCo's forward dynamics at (q, q̇, u)
    a_mj = plant.data.qacc[plant._dadr]
    # ≈ 0.5 rad/s² residual on joint 1 at speed: the MJCF's gripper jaw is a slide joint with its own
    # armature that the closed-form model lumps into the last link; a sign or unit error is ~30 rad/s².
    np.testing.assert_allclose(a_mj, ARM.acceleration(q, qd, u), rtol=0.02, atol=1.0)


def test_rating_closed_form():
    geom = ArmGeometry.from_vehicle(VEHICLE)
    rated, reach, amp = arm_rating(ARM, geom)
    assert reach == pytest.approx(0.14 + 0.12 + 0.06)
    own = ARM.dynamics.gravity_vector(np.array([0.0, math.pi / 2, 0.0]))[1]
    assert rated == pytest.approx((0.7 - own) / (9.80665 * reach))
    assert amp == pytest.approx(5.0 / 19.6133 * rated * 9.80665 * reach)


def _check_result(r, out_dir):
    assert r.tables and all(t.rows for t in r.tables)
    assert r.figures and all(p.exists() and p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in r.figures)
    assert not r.non_finite()
    for cond, laws in r.metrics.items():
        for law, ms in laws.items():
            for metric, v in ms.items():
                assert math.isfinite(v) or (v == math.inf and metric.startswith("convergence_time")) or \
                    (v == math.inf and cond == "paper_uncertain"), f"{cond}.{law}.{metric} = {v}"
    report = write_report([r], out_dir)
    payload = json.loads((out_dir / "results.json").read_text())
    assert set(payload) == {r.name}
    assert "How ours compares" in report.read_text()


@pytest.fixture(scope="module")
def short_ctx(tmp_path_factory):
    return StudyContext(out_dir=tmp_path_factory.mktemp("arm_studies"), duration_scale=0.05)


def test_seed002_short(short_ctx):
    r = get_study("seed002-arm").run(short_ctx)
    _check_result(r, short_ctx.out_dir)
    head = r.tables[0]
    paper_rows = {row[1]: row for row in head.rows if str(row[0]).startswith("paper")}
    assert paper_rows["ntsmc"][2:5] == (SEED002_TABLE2["ntsmc"]["rms"][0], SEED002_TABLE2["ntsmc"]["iae"][0],
                                        SEED002_TABLE2["ntsmc"]["itae"][0])
    assert len(r.metrics) == 14 and set(r.metrics["omega_1"]) == {"ntsmc", "ctc", "pid", "ntsmc(ζ=100)"}
    for law in ("ntsmc", "ctc", "pid"):
        assert {f"{k}_joint{j}" for k in ("rms", "iae", "itae", "robustness_deviation") for j in (1, 2, 3)} \
            <= set(r.metrics["omega_0"][law])
        # without disturbance the deviation from itself is not reported; at ω_d = 0 the disturbance is the
        # constant [A, 0, A]: joint 2's error is unchanged only if the joints do not couple — they do, a little
        assert "robustness_deviation_joint1" not in r.metrics["undisturbed"][law]
        assert r.metrics["omega_0"][law]["robustness_deviation_joint1"] > 0


def test_seed003_short(short_ctx):
    r = get_study("seed003-arm").run(short_ctx)
    _check_result(r, short_ctx.out_dir)
    # the gain-validation table is validate_smc_gains itself, with the paper's Table 3 beside it
    # two evaluations of eq. 33 (on a closed-loop run from the paper's 5 N·m, the headline; on the plan), each
    # beside the paper's joints 1-3, then the paper's wrist joints alone
    val = r.tables[1]
    assert [row[-3:] for row in val.rows] == [p[1:] for p in SEED003_TABLE3[:3]] * 2 + [p[1:] for p in SEED003_TABLE3[3:]]
    assert [row[0] for row in val.rows[:3]] == ["on a closed-loop run from 5 N·m (the paper's method)"] * 3
    assert [row[0] for row in val.rows[3:6]] == ["on the plan, ė = 0"] * 3
    from uamctl.references.lspb import Lspb
    t = np.arange(0.0, 4.5, 0.005)
    q, qd, qdd = Lspb(np.zeros(3), [math.pi / 3, math.pi / 2, math.pi / 4], 4.0).sample(t)
    direct = validate_smc_gains(ARM, t, q, qd, qdd, 10.0, 0.1)
    for row, run_row, j in zip(val.rows[3:6], val.rows[:3], direct.joints, strict=True):
        assert row[2] == pytest.approx(j.tau0_nm) and row[3] == pytest.approx(j.v0_v)
        # the run's chattering puts ė ≠ 0 into M c ė: its bound is above the plan's on every joint
        assert run_row[2] > row[2]
    sweep = r.metrics["sample_time_sweep"]
    assert {k.rsplit(" @ ", 1)[1] for k in sweep} == {"0.5 ms", "1 ms", "2 ms", "5 ms"} and len(sweep) == 16
    assert any("the paper's hardware" in str(row[0]) for row in r.tables[3].rows)
    assert (short_ctx.out_dir / "seed003-arm_sample_time_sweep.png").stat().st_size > 10_000
    chat = r.metrics["chattering"]
    assert all(chat[k]["velocity_error_rms_joint1"] > 0 for k in chat if not k.endswith("true velocity"))
    assert all(chat[k]["velocity_error_rms_joint1"] == 0 for k in chat if k.endswith("true velocity"))


def test_seed004_short(short_ctx):
    r = get_study("seed004-arm").run(short_ctx)
    _check_result(r, short_ctx.out_dir)
    assert set(r.metrics) == {"noise", "noise_kf_position", "noise_free", "disturbance"}
    tuned = {f"{k} (tuned)" for k in ("abstgsmc", "ansmc", "pid")}
    assert set(r.metrics["noise"]) == {"abstgsmc", "ansmc", "pid", "abstgsmc (paper reconstruction)"} | tuned
    head = r.tables[0]
    assert [row[1] for row in head.rows] == [1.5, 3.0, math.inf] + [1.5] + [1.5, 3.0, math.inf]
    # the shipped tuned gains are the ones the study ran (validated, and different from the defaults)
    from uamctl.control.registry import load_gains_file
    from uamctl.study.arm_seed004 import TUNED_GAINS
    assert load_gains_file(TUNED_GAINS, "arm", "abstgsmc").lam != 15.0


def test_seed004_takes_tuned_gains_from_a_gains_file(tmp_path):
    from uamctl.tune.gains_file import write_gains_file

    path = tmp_path / "tuned.toml"
    write_gains_file(path, "arm", "pid", {"kp": 20.0, "ki": 1.0, "kd": 1.0})
    ctx = StudyContext(out_dir=tmp_path, duration_scale=0.05, make_figures=False, gains_path=path)
    r = get_study("seed004-arm").run(ctx)
    assert {"abstgsmc", "ansmc", "pid", "pid (gains file)"} <= set(r.metrics["noise"])
    assert r.metrics["noise_free"]["pid (gains file)"]["rms_joint1"] != r.metrics["noise_free"]["pid"]["rms_joint1"]
    assert not r.non_finite()


def test_seed004_stewart_short(tmp_path):
    """The paper's own plant: every row on both noise readings and noise-free, CIs around the
    seed mean, the figures written; the noise-free SMC laws converge into the band."""
    ctx = StudyContext(out_dir=tmp_path, duration_scale=0.06, make_figures=True, seeds=2)
    r = get_study("seed004-stewart").run(ctx)
    assert set(r.metrics) == {"noise", "noise_mm2", "noise_free"}
    from uamctl.study import seed004_stewart as st

    rows = {"abstgsmc (paper reconstruction)", "abstgsmc (product)", "ansmc", "pid (six-channel)"}
    tuned = set(st.tuned_rows(st.TUNED_GAINS))     # the shipped equal-budget tuned rows, one per compared row
    assert tuned == {f"{row} (tuned)" for row in rows}
    assert set(r.metrics["noise_mm2"]) == rows | tuned
    for row in rows | tuned:
        m = r.metrics["noise_mm2"][row]
        assert m["seeds"] == 2
        assert m["rms_position_m_ci_low"] <= m["rms_position_m"] <= m["rms_position_m_ci_high"]
    assert r.metrics["noise_free"]["abstgsmc (paper reconstruction)"]["rms_position_m"] < 0.03
    assert [row[1] for row in r.tables[0].rows] == [1.5, 1.5, 3.0, math.inf] * 2
    for fig in r.figures:
        assert fig.stat().st_size > 10_000
    report = write_report([r], tmp_path)
    assert "seed004-stewart" in report.read_text()
    json.loads((tmp_path / "results.json").read_text())


def test_seed004_fivebar_and_seed002_mobman_short(tmp_path):
    ctx = StudyContext(out_dir=tmp_path, duration_scale=0.05, make_figures=False)
    fb = get_study("seed004-fivebar").run(ctx)
    rows = {"abstgsmc (paper reconstruction)", "abstgsmc (product)", "ansmc", "pid"}
    assert set(fb.metrics["experiment"]) == rows | {f"{row} (tuned)" for row in rows}   # the shipped tuned rows
    assert not fb.non_finite()
    ctx = StudyContext(out_dir=tmp_path, duration_scale=0.005, make_figures=True)
    mm = get_study("seed002-mobman").run(ctx)
    assert set(mm.metrics) == {"table2", "uncertain"}
    head = mm.tables[0]
    assert [r[0] for r in head.rows[:3]] == ["paper Table 2"] * 3
    assert head.rows[2][2] == SEED002_TABLE2["ntsmc"]["rms"][0]
    # no tuned row on this plant today: said in the table and the notes, with the measured cost per evaluation
    assert head.rows[-1][:2] == ("tuned", "not run")
    assert any(n.startswith("'tuned' row: not run") and "CPU-s" in n for n in mm.notes)
    assert all(mm.metrics["table2"][k]["cpu_time_s"] > 0 for k in ("ntsmc", "ctc", "pid"))
    assert all(mm.metrics["table2"][k]["rms_x"] >= 0 for k in ("ntsmc", "ctc", "pid"))
    assert (tmp_path / "seed002-mobman_table2.png").stat().st_size > 10_000
