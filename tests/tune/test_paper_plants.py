"""Equal-budget tuning on Barghandan 2023's own plants: the objective is the study's own run, the
file round-trips into the study's '(tuned)' rows, bad files are refused."""

import math

import pytest

from uamctl.config.schema import ConfigError
from uamctl.study import seed004_fivebar
from uamctl.study.base import StudyContext
from uamctl.tune.closed_loop import FAILED_FITNESS
from uamctl.tune.gains_file import file_header
from uamctl.tune.paper_plants import PaperPlantObjective, _rows, read_tuned, tune_study


def test_objective_is_the_study_run_and_refused_gains_fail():
    o = PaperPlantObjective("seed004-fivebar", "pid", 0.3)
    j = o({})
    assert math.isfinite(j) and 0 < j < FAILED_FITNESS
    assert o({"kp": 2.0 * _rows("seed004-fivebar")["pid"][1]["kp"]}) != j      # the gains reach the run
    assert PaperPlantObjective("seed004-fivebar", "ansmc", 0.3)({"lam": -1.0}) == FAILED_FITNESS
    with pytest.raises(ConfigError, match="no paper-plant tuning"):
        PaperPlantObjective("seed002-mobman", "ntsmc", 1.0)({})


def test_tuned_file_round_trips_into_the_study_rows(tmp_path, monkeypatch):
    text = tune_study("seed004-fivebar", generations=1, popsize=2, seed=1, workers=1, duration_s=0.2, progress=False)
    path = tmp_path / "fb.toml"
    path.write_text(text)
    got = read_tuned(path, seed004_fivebar.study_rows())
    assert set(got) == set(seed004_fivebar.study_rows())                     # every compared row, one budget
    assert got["abstgsmc (paper reconstruction)"]["surface"] == "terminal"    # the row's base gains are kept
    head = file_header(path)
    assert "budget (1 generations x 2)" in head[0] and len(head) == 2 + len(got)
    monkeypatch.setattr(seed004_fivebar, "TUNED_GAINS", path)
    r = seed004_fivebar.Seed004Fivebar().run(StudyContext(out_dir=tmp_path, duration_scale=0.02, make_figures=False))
    assert {f"{row} (tuned)" for row in got} <= set(r.metrics["experiment"])
    assert any("'(tuned)' rows: every compared row tuned" in n for n in r.notes)


def test_bad_tuned_files_are_refused(tmp_path):
    rows = seed004_fivebar.study_rows()
    p = tmp_path / "bad.toml"
    p.write_text('["no such row"]\nlaw = "pid"\n')
    with pytest.raises(ConfigError, match="is not a row of the study"):
        read_tuned(p, rows)
    p.write_text('["pid"]\nlaw = "ansmc"\n')
    with pytest.raises(ConfigError, match="the row's law is 'pid'"):
        read_tuned(p, rows)
    p.write_text('["pid"]\nlaw = "pid"\nkp = -3.0\n')
    with pytest.raises(ConfigError):
        read_tuned(p, rows)
    assert read_tuned(tmp_path / "missing.toml", rows) == {}


@pytest.mark.parametrize("module", ["seed004_stewart", "seed004_fivebar"])
def test_the_shipped_tuned_rows_load_for_every_compared_row(module):
    import importlib

    m = importlib.import_module(f"uamctl.study.{module}")
    rows = m.LAWS if module == "seed004_stewart" else m.study_rows()
    assert m.TUNED_GAINS.is_file(), f"{m.TUNED_GAINS.name} is not shipped"
    assert set(read_tuned(m.TUNED_GAINS, rows)) == set(rows)
    assert "same optimizer (CMA-ES)" in file_header(m.TUNED_GAINS)[0]
