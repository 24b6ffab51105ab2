"""``uamctl campaign`` from the command line: a real (short) flight-level campaign, its outputs, resume."""

import json

import pytest

from uamctl.cli.main import main


def test_cli_refuses_bad_input(tmp_path, capsys):
    assert main(["campaign", "seed004-arm"]) == 2
    assert "that study has no campaign yet" in capsys.readouterr().err
    assert main(["campaign", "nope"]) == 2
    assert main(["campaign", "seed000-square", "--scale", "0"]) == 2
    assert main(["campaign", "seed000-square", "--runs", "0"]) == 2
    assert main(["campaign", "seed000-square", "--laws", "gftsmc,lqr"]) == 2
    assert "'lqr' is not a law of this campaign" in capsys.readouterr().err
    assert main(["campaign", "seed000-square", "--executor", "local", "--address", "1.2.3.4:6379"]) == 2
    bad = tmp_path / "c.toml"
    bad.write_text('[campaign]\nlaws = ["gftsmc"]\n[conditions.x]\nlink_loss = 1.5\n')
    assert main(["campaign", str(bad)]) == 2
    assert "link_loss" in capsys.readouterr().err
    g = tmp_path / "g.toml"
    g.write_text("[attitude.iohtc]\nk = [2.0, 2.0, 0.5]\n")
    assert main(["campaign", "seed000-square", "--gains", str(g)]) == 2
    assert "no [position.LAW] table" in capsys.readouterr().err


@pytest.mark.slow
def test_cli_campaign_flies_reports_and_resumes(tmp_path, capsys):
    camp = tmp_path / "c.toml"
    camp.write_text("""
[campaign]
name = "short"
laws = ["gftsmc", "pid"]
[scenario]
mission = "square"
duration_s = 1.0
physics_dt_s = 0.001
[conditions.gusty]
wind_speed_m_s = {uniform = [1.0, 2.0]}
link_latency_s = 0.008
link_loss = 0.02
motor_thrust_loss = 0.05
sensor_noise_scale = 1.5
payload_kg = 0.05
""")
    out = tmp_path / "out"
    argv = ["campaign", str(camp), "--runs", "2", "--workers", "2", "--out", str(out)]
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "short / gusty: mean [95 % CI] over 2 runs per law" in text
    data = json.loads((out / "results.json").read_text())["short"]
    cell = data["gusty"]["gftsmc"]["rms_m"]
    assert cell["n"] == 2 and cell["ci95"][0] <= cell["mean"] <= cell["ci95"][1]
    assert data["gusty"]["pid"]["fail_crash"]["n"] == 2
    assert data["gusty"]["gftsmc"]["fail_payload_strike"]["k"] == 0  # no gripped payload here
    assert "gftsmc-pid" in data["gusty"]["paired"]
    assert data["_meta"]["records_ok"] == 4 and data["_meta"]["conditions_knobs"]["gusty"]["link_loss"] == "0.02"
    report = (out / "report.md").read_text()
    assert "## Condition `gusty`" in report and "Wilson" in report
    assert sorted(p.name for p in (out / "figures").iterdir()) == [
        "short_gusty_distributions.png", "short_gusty_effort_tracking.png", "short_gusty_paired.png"]
    lines = (out / "runs.jsonl").read_text().splitlines()
    assert len(lines) == 1 + 4
    assert main(argv) == 0                       # again: everything resumed, nothing flown
    assert "0 runs run now (4 resumed)" in capsys.readouterr().out
    assert (out / "runs.jsonl").read_text().splitlines() == lines
    assert json.loads((out / "results.json").read_text())["short"]["gusty"] == data["gusty"]


def test_study_seeds_refusals(tmp_path, capsys):
    assert main(["study", "seed002-arm", "--seeds", "3", "--out", str(tmp_path)]) == 2
    assert "seed002-arm is deterministic" in capsys.readouterr().err
    assert main(["study", "seed004-arm", "--seeds", "0", "--out", str(tmp_path)]) == 2
    assert main(["study", "seed001-attitude", "--stand-seeds", "0", "--out", str(tmp_path)]) == 2
    g = tmp_path / "g.toml"
    g.write_text("[attitude.iohtc]\nk = [2.0, 2.0, 0.5]\n")
    assert main(["study", "seed000-square", "--gains", str(g), "--seeds", "1", "--out", str(tmp_path)]) == 2
    assert "give --seeds N >= 2" in capsys.readouterr().err
    # seed001-attitude's own 'tuned' rows take the file without --seeds, but need both tables
    assert main(["study", "seed001-attitude", "--gains", str(g), "--out", str(tmp_path)]) == 2
    assert r"missing: [attitude.ibssmc]" in capsys.readouterr().err
    assert main(["study", "seed001-attitude", "--seeds", "-1", "--out", str(tmp_path)]) == 2
