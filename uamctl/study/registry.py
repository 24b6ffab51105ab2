"""Study names (part of the CLI) -> study factories. Heavy modules import lazily."""

from __future__ import annotations

import importlib
from dataclasses import dataclass

from uamctl.study.base import Study

# name -> "module:Class"
STUDIES: dict[str, str] = {
    "seed000-square": "uamctl.study.seed000:Seed000Square",
    "seed000-spiral": "uamctl.study.seed000:Seed000Spiral",
    "seed001-attitude": "uamctl.study.seed001:Seed001Attitude",
    "seed002-arm": "uamctl.study.arm_seed002:Seed002Arm",
    "seed002-mobman": "uamctl.study.seed002_mobman:Seed002Mobman",
    "seed003-arm": "uamctl.study.arm_seed003:Seed003Arm",
    "seed004-arm": "uamctl.study.arm_seed004:Seed004Arm",
    "seed004-stewart": "uamctl.study.seed004_stewart:Seed004Stewart",
    "seed004-fivebar": "uamctl.study.seed004_fivebar:Seed004Fivebar",
}



@dataclass(frozen=True, slots=True)
class SeedPolicy:
    """How a study runs over seeds when ``uamctl study`` is given ``--seeds N`` (``default``: without it).

    ``how``: ``campaign`` — the study's own rows at the first seed, plus its campaign
    (:mod:`uamctl.campaign.presets`) over N seeds, paired, with CIs and the paper's claims judged
    where the CIs separate (and ``StudyContext.seeds`` = N for rows the study repeats itself);
    ``context`` — the study runs its noisy conditions over ``StudyContext.seeds`` = N itself;
    ``repeat`` — the whole study is run N times (seeds SEED..SEED+N-1) and every metric gets its
    mean and CI over them (:func:`uamctl.campaign.over_seeds.repeat_study`); ``deterministic`` — no
    random input at all (noise-free plant, fixed disturbances): one run is the result, N > 1 is refused.
    """

    default: int
    how: str
    why: str


# 10 where sensor noise, gusts or measurement noise make one run a sample (issue 14: "default >= 10
# where noise or disturbance matters"); 1 where the plant is deterministic.
SEEDS: dict[str, SeedPolicy] = {
    "seed000-square": SeedPolicy(10, "campaign", "flight level: each seed draws the campaign's gusty, mis-modelled condition"),
    "seed000-spiral": SeedPolicy(10, "campaign", "flight level: each seed draws the campaign's gusty, mis-modelled condition"),
    "seed001-attitude": SeedPolicy(10, "campaign", "the SITL estimator's noise (flight and gimbal-stand rows)"),
    "seed002-arm": SeedPolicy(1, "deterministic", "noise-free arm model, fixed payload and disturbance conditions"),
    "seed002-mobman": SeedPolicy(1, "deterministic", "noise-free mobile manipulator, the paper's fixed disturbance"),
    "seed003-arm": SeedPolicy(1, "deterministic", "noise-free arm, a fixed step disturbance"),
    "seed004-arm": SeedPolicy(10, "repeat", "Gaussian measurement noise (the paper's variance 0.0005) on the joints"),
    "seed004-stewart": SeedPolicy(10, "context", "Gaussian measurement noise on the legs (the paper's variance)"),
    "seed004-fivebar": SeedPolicy(1, "deterministic", "noise-free five-bar, no random input"),
}
SEED_HOWS = ("campaign", "context", "repeat", "deterministic")


def seed_policy(name: str) -> SeedPolicy:
    return SEEDS[name]


def study_names() -> list[str]:
    return list(STUDIES)


def get_study(name: str) -> Study:
    try:
        target = STUDIES[name]
    except KeyError:
        raise KeyError(f"unknown study {name!r}; known: {', '.join(STUDIES) or 'none'}, all") from None
    module, cls = target.split(":")
    return getattr(importlib.import_module(module), cls)()
