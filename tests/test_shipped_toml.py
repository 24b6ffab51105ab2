"""Every campaign and gains TOML the repository ships loads and validates as written: the gains files
in uamctl/data/, the campaign examples of docs/ and of the campaign spec's docstring; and a gains
file written while IBSSMC's gains were scalars loads with the meaning it had."""

import re
import textwrap
import tomllib
from pathlib import Path

import pytest

import uamctl.campaign.spec as spec_module
from uamctl.campaign.spec import load_campaign_file
from uamctl.config.schema import ConfigError
from uamctl.control.registry import LAW_KINDS, load_gains_file

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "uamctl" / "data"
GAINS_FILES = sorted(p for p in DATA.glob("*.toml") if "gains" in p.name)


def _doc_toml_blocks() -> list[tuple[str, str]]:
    out = []
    for md in sorted([ROOT / "README.md", *(ROOT / "docs").glob("*.md")]):
        for i, block in enumerate(re.findall(r"```toml\n(.*?)```", md.read_text(), re.S)):
            out.append((f"{md.relative_to(ROOT)}#{i}", block))
    doc = spec_module.__doc__ or ""
    m = re.search(r"A campaign file \(TOML\)::\n\n(.*?)\n\n(?=\S)", doc, re.S)
    assert m, "the campaign spec's docstring example moved: update this test"
    out.append(("uamctl/campaign/spec.py docstring", textwrap.dedent(m.group(1))))
    return out


def test_there_is_something_to_check():
    assert len(GAINS_FILES) >= 2
    assert any(name.startswith("docs/campaigns.md") for name, _ in _doc_toml_blocks())


@pytest.mark.parametrize("path", GAINS_FILES, ids=lambda p: p.name)
def test_shipped_gains_files_load_every_table(path):
    raw = tomllib.loads(path.read_text())
    assert raw, path
    for kind, tables in raw.items():
        assert kind in LAW_KINDS, f"{path.name}: [{kind}] is not a kind of law"
        for law in tables:
            load_gains_file(path, kind, law)       # raises ConfigError naming the key if it does not validate


@pytest.mark.parametrize("name,text", _doc_toml_blocks(), ids=[n for n, _ in _doc_toml_blocks()])
def test_documented_campaign_files_load(name, text, tmp_path):
    raw = tomllib.loads(text)
    assert "campaign" in raw, f"{name}: a ```toml block that is not a campaign file: teach this test its loader"
    # a law's gains file is read beside the campaign file: give it the tables the example names
    for item in raw["campaign"]["laws"]:
        if isinstance(item, dict) and "gains" in item:
            kind = "attitude" if raw.get("scenario", {}).get("mission") == "attitude-sinusoid" else "position"
            (tmp_path / item["gains"]).write_text(f"[{kind}.{item['law']}]\n")
    f = tmp_path / "campaign.toml"
    f.write_text(text)
    spec = load_campaign_file(f)
    assert spec.laws and spec.conditions


OLD_COMPARE = """\
# uamctl tune --compare iohtc,ibssmc --objective step --plant flight --generations 6 --popsize 6 --seed 1 --seeds 1
[attitude.ibssmc]
c1 = 5.246045646327839
c2 = 5.927301540408309
lam = 4.144824720740016
k_switch = 11.429868141307292
upsilon_rad_s = 0.05438767886100889
integral_limit_rad_s = 0.5
"""


def test_a_gains_file_from_before_ibssmc_was_per_axis_loads_with_its_meaning(tmp_path):
    f = tmp_path / "compare.toml"
    f.write_text(OLD_COMPARE)
    g = load_gains_file(f, "attitude", "ibssmc")
    assert g.c1 == (5.246045646327839,) * 3 and g.k_switch == (11.429868141307292,) * 3
    assert g.integral_limit_rad_s == 0.5                      # a scalar field stays a scalar
    f.write_text(OLD_COMPARE.replace("c1 = 5.246045646327839", "c1 = true"))
    with pytest.raises(ConfigError, match="c1"):
        load_gains_file(f, "attitude", "ibssmc")              # a bool is not a gain, per axis or not
    f.write_text(OLD_COMPARE.replace("c1 = 5.246045646327839", "c1 = -1.0"))
    with pytest.raises(ConfigError, match=r"c1\[0\]"):
        load_gains_file(f, "attitude", "ibssmc")              # the repeated value is range-checked as usual
