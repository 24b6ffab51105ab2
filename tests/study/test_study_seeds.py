"""How many seeds each study runs by default, and a study repeated over seeds: CIs, paired verdicts."""

import json

import pytest

from uamctl.campaign.over_seeds import add_to_study, claim_rows, repeat_study
from uamctl.cli.main import main
from uamctl.cli.study import seeds_for
from uamctl.config.schema import ConfigError
from uamctl.study.base import StudyContext, StudyResult
from uamctl.study.registry import SEED_HOWS, SEEDS, study_names


def test_every_study_has_a_seed_policy_and_noisy_ones_default_to_ten():
    assert set(SEEDS) == set(study_names())
    for name, p in SEEDS.items():
        assert p.how in SEED_HOWS and p.why, name
        if p.how == "deterministic":
            assert p.default == 1, name
        else:
            assert p.default >= 10, name      # issue 14: ">= 10 where noise or disturbance matters"
    from uamctl.campaign.presets import PRESETS

    assert {n for n, p in SEEDS.items() if p.how == "campaign"} == set(PRESETS)


def test_seeds_for_defaults_overrides_and_deterministic_studies():
    assert seeds_for("seed000-square", None, True) == 10
    assert seeds_for("seed000-square", 1, True) == 1            # the quick look stays available
    assert seeds_for("seed004-arm", 3, True) == 3
    assert seeds_for("seed002-arm", None, True) == 1
    assert seeds_for("seed002-arm", 5, False) == 1              # 'all --seeds 5': one run where nothing is random
    with pytest.raises(ConfigError, match="deterministic"):
        seeds_for("seed002-arm", 5, True)


class _Noisy:
    """A study whose laws' metric is its noise draw plus a law offset: abstgsmc lower by 1.0 than
    ansmc in 'noise' (its RMS equal to ansmc's), PID never converging, every law identical in
    'noise_free' (deterministic)."""

    name = "seed004-arm"
    title = "toy"

    def __init__(self) -> None:
        self.seen: list[tuple[int, bool]] = []

    def run(self, ctx: StudyContext) -> StudyResult:
        import numpy as np

        self.seen.append((ctx.seed, ctx.make_figures))
        e = float(np.random.default_rng(ctx.seed).normal(0.0, 0.1))
        r = StudyResult(self.name, self.title, "toy")
        for law, off in (("abstgsmc", 0.0), ("ansmc", 1.0), ("pid", float("inf"))):   # PID never converges
            r.put("noise", law, "convergence_time_s", 2.0 + off + e)
            r.put("noise", law, "steady_rms_second_half", 0.1 + e if law != "pid" else float("inf"))
            r.put("noise_free", law, "convergence_time_s", 1.0)
        return r


def test_repeat_study_pairs_the_seeds_and_judges_only_the_noisy_conditions(tmp_path):
    s = _Noisy()
    first, res = repeat_study(s, StudyContext(out_dir=tmp_path, seed=7, make_figures=True), 6)
    assert s.seen == [(7, True)] + [(7 + i, False) for i in range(1, 6)]   # figures from the first seed only
    assert first.metrics["noise"]["abstgsmc"]["convergence_time_s"] == s.run(StudyContext(tmp_path, seed=7)).metrics[
        "noise"]["abstgsmc"]["convergence_time_s"]
    st = res.stats["noise"]["abstgsmc"]["convergence_time_s"]
    assert st["n"] == 6 and st["ci95"][0] <= st["mean"] <= st["ci95"][1] and st["ci95"][0] < st["ci95"][1]
    pair = res.stats["noise"]["paired"]["abstgsmc-ansmc"]["convergence_time_s"]
    assert pair["ci95"] == pytest.approx([-1.0, -1.0]) and pair["separated"]   # the noise cancels in the pairs
    rows = {(r[0], r[2], r[3]): r[-1] for r in claim_rows("seed004-arm", res)}
    assert rows[("noise", "abstgsmc < ansmc", "convergence_time_s")] == "reproduces (a lower)"
    assert rows[("noise", "abstgsmc < pid", "convergence_time_s")] == "reproduces (pid never finite where abstgsmc is)"
    pairs = {(r[0], r[2], r[3]): r[5] for r in claim_rows("seed004-arm", res)}
    assert pairs[("noise", "abstgsmc < pid", "convergence_time_s")] == "0 (+6 only a finite, +0 only b)"
    assert pairs[("noise", "abstgsmc < ansmc", "convergence_time_s")] == "6"
    assert rows[("noise", "abstgsmc < ansmc", "steady_rms_second_half")] == "no verdict: the CI includes 0"  # equal
    assert not any(c == "noise_free" for c, _, _ in rows)       # the claim is the paper's under noise
    add_to_study(first, res, "arm", 1.0, ("convergence_time_s", "steady_rms_second_half"))
    m = first.metrics["noise_over_seeds"]
    assert m["abstgsmc"]["convergence_time_s_n"] == 6.0
    assert m["abstgsmc"]["convergence_time_s_ci95_lo"] <= m["abstgsmc"]["convergence_time_s_mean"]
    assert m["pid"]["steady_rms_second_half_n_nonfinite"] == 6.0
    assert "steady_rms_second_half_mean" not in m["pid"]        # never finite: no mean, no NaN in the JSON
    assert not first.non_finite()
    titles = [t.title for t in first.tables]
    assert "over 6 seeds (noise, 100 % of the duration): mean [95 % bootstrap CI]" in titles
    with pytest.raises(ValueError):
        repeat_study(s, StudyContext(out_dir=tmp_path), 1)


def test_one_finite_pair_is_no_verdict_and_says_why():
    from uamctl.campaign.over_seeds import claim_verdict
    from uamctl.campaign.stats import paired

    assert claim_verdict(paired([1.0, float("inf")], [2.0, float("inf")])) == "no verdict: one pair with both finite"
    assert claim_verdict(paired([1.0, 1.5, 1.2], [2.0, 2.4, 2.1])) == "reproduces (a lower)"


def test_study_cli_repeats_seed004_arm_over_seeds(tmp_path, capsys):
    out = tmp_path / "o"
    assert main(["study", "seed004-arm", "--seeds", "2", "--scale", "0.05", "--no-figures", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "seed004-arm: running (2 seeds, repeat)" in text and "CPU-minutes" in text
    data = json.loads((out / "results.json").read_text())["seed004-arm"]
    cell = data["noise_over_seeds"]["ansmc"]
    assert cell["rms_joint1_n"] == 2.0 and cell["rms_joint1_ci95_lo"] <= cell["rms_joint1_mean"] <= cell["rms_joint1_ci95_hi"]
    report = (out / "report.md").read_text()
    assert "over 2 seeds (noise, 5 % of the duration)" in report
    assert "paired a − b, mean [95 % CI]" in report
    assert "Seeds: 2 (--seeds; Gaussian measurement noise" in report
