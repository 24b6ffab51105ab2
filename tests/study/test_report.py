import json
import math

import pytest

from uamctl.study.base import StudyContext, StudyResult, Table
from uamctl.study.report import table_markdown, write_report


def test_report_writes_tables_and_standard_json(tmp_path):
    r = StudyResult(name="demo", title="Demo study", paper="seed 999")
    r.put("nominal", "gftsmc", "convergence_time_s", 0.4)
    r.put("nominal", "smc", "convergence_time_s", math.inf)
    r.tables.append(Table("T", ("law", "t_s"), (("gftsmc", 0.4), ("smc", math.inf))))
    r.notes.append("SMC never settles inside 0.01 m")
    report = write_report([r], tmp_path / "o", tmp_path / "m.json")
    text = report.read_text()
    assert "| gftsmc | 0.4 |" in text and "| smc | ∞ |" in text
    assert "SMC never settles" in text
    data = json.loads((tmp_path / "m.json").read_text())
    assert data == {"demo": {"nominal": {"gftsmc": {"convergence_time_s": 0.4}, "smc": {"convergence_time_s": "inf"}}}}


def test_nan_metrics_are_flagged():
    r = StudyResult(name="x", title="x", paper="")
    r.put("c", "law", "ise", float("nan"))
    r.put("c", "law", "t", math.inf)
    assert r.non_finite() == ["c.law.ise"]


def test_table_rejects_ragged_rows_and_formats_small_numbers():
    with pytest.raises(ValueError, match="has 1 cells"):
        Table("bad", ("a", "b"), (("x",),))
    assert "3.710e-06" in table_markdown(Table("t", ("v",), ((3.71e-6,),)))


def test_context_validates_scale(tmp_path):
    with pytest.raises(ValueError):
        StudyContext(out_dir=tmp_path, duration_scale=0.0)
