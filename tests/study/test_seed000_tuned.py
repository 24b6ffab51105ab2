"""seed000's 'tuned' rows: each path's own gain set (the paper had a table per path), both laws needed."""

import pytest

from uamctl.config.schema import ConfigError
from uamctl.study import seed000
from uamctl.tune.gains_file import gains_toml


def _file(tmp_path, laws=("gftsmc", "ftsmc"), **over):
    text = "# made by a test\n" + "\n".join(gains_toml("position", law, over.get(law, {})) for law in laws)
    p = tmp_path / "g.toml"
    p.write_text(text)
    return p


def test_each_path_reads_its_own_file_and_both_laws(tmp_path, monkeypatch):
    assert seed000.TUNED_GAINS["square"] != seed000.TUNED_GAINS["spiral"]
    p = _file(tmp_path, gftsmc={"alpha": 2.0}, ftsmc={"beta": 0.3})
    rows = seed000.tuned_variants("spiral", p)
    assert rows == {"gftsmc_tuned": ("gftsmc", None, {"alpha": 2.0}), "ftsmc_tuned": ("ftsmc", None, {"beta": 0.3})}
    monkeypatch.setattr(seed000, "TUNED_GAINS", {"square": tmp_path / "none.toml", "spiral": p})
    assert list(seed000.flight_rows("spiral")) == [*seed000.LAWS, "gftsmc_tuned", "ftsmc_tuned"]
    assert seed000.flight_rows("spiral")["ftsmc_alpha"] == ("ftsmc", {"alpha": seed000.FTSMC_ALPHA})
    assert list(seed000.flight_rows("square")) == list(seed000.LAWS)        # no file: no tuned rows


def test_a_tuned_law_without_its_tuned_baseline_or_with_bad_gains_is_refused(tmp_path):
    with pytest.raises(ConfigError, match=r"\[position.ftsmc\] is missing"):
        seed000.tuned_variants("square", _file(tmp_path, laws=("gftsmc",)))
    with pytest.raises(ConfigError):
        seed000.tuned_variants("square", _file(tmp_path, gftsmc={"alpha": -1.0}))
