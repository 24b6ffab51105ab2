"""``uamctl laws``: listing, gains reference and gains-file check."""

from __future__ import annotations

from uamctl.cli.main import main


def test_list_and_reference(capsys):
    assert main(["laws"]) == 0
    out = capsys.readouterr().out
    assert "* gftsmc" in out and "* iohtc" in out and "ibssmc" in out
    assert main(["laws", "position", "gftsmc"]) == 0
    out = capsys.readouterr().out
    assert "integral_gain" in out and "limits.up_m_s2" in out and "[1e-06, 100.0]" in out
    assert main(["laws", "attitude", "lqr"]) == 2


def test_check_gains_file(tmp_path, capsys):
    f = tmp_path / "g.toml"
    f.write_text("[attitude.iohtc]\nk1 = [30.0, 30.0, 8.0]\n")
    assert main(["laws", "attitude", "iohtc", "--check", str(f)]) == 0
    assert "OK" in capsys.readouterr().out
    f.write_text("[attitude.iohtc]\nk1 = [30.0, 30.0]\n")
    assert main(["laws", "attitude", "iohtc", "--check", str(f)]) == 1
    assert "attitude.iohtc.k1: expected 3 values, got 2" in capsys.readouterr().out
