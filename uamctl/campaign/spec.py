"""What a campaign is: laws, a scenario, and per condition the distributions of what varies.

A campaign file (TOML)::

    [campaign]
    name = "gusty-square"
    laws = ["gftsmc", "ftsmc", "smc", "pid"]        # or tables: {law = "gftsmc", label = "gftsmc-tuned", gains = "t.toml"}
    seed = 0                                         # the campaign's seed: run i of a condition samples from (seed, condition, i)

    [scenario]
    mission = "square"           # square | spiral (position laws) | attitude-sinusoid (attitude laws)
    level = "flight"             # flight (companion → PX4 rate loop → MuJoCo) | model (τ on the MuJoCo model)
    duration_s = 25.0            # scaled by --scale
    attitude_law = "iohtc"       # the attitude law under a position law (flight level)
    geofence_m = 1.5             # |truth − reference| beyond this = a geofence failure

    [conditions.gusty]           # every knob below is a number (fixed) or a distribution
    wind_speed_m_s = {uniform = [0.0, 4.0]}
    wind_direction_deg = {uniform = [0.0, 360.0]}
    payload_kg = {choice = [0.0, 0.1, 0.2]}
    mass_scale = {normal = [1.0, 0.05], clip = [0.8, 1.2]}
    payload_offset_frd_m = [{uniform = [-0.05, 0.05]}, 0.0, 0.1]

Distributions: ``{uniform = [lo, hi]}``, ``{loguniform = [lo, hi]}``, ``{normal = [mean, sd]}`` (with
an optional ``clip = [lo, hi]``), ``{choice = [a, b, ...]}``, ``{bernoulli = p}`` (true with
probability p). Every knob is listed in :data:`KNOBS` with its meaning, unit and range; an unknown
key, a value out of range, or a knob the chosen level cannot apply is a :class:`ConfigError`.

Pairing: run ``i`` of a condition draws its sample from a generator seeded by
``(campaign seed, crc32(condition), i)``, independent of the law and of how many runs are asked,
so every law meets the same conditions and a campaign can be extended (100 → 200 runs) reusing
its first runs.
"""

from __future__ import annotations

import hashlib
import json
import math
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uamctl.config.schema import ConfigError, load_toml


@dataclass(frozen=True, slots=True)
class Knob:
    doc: str
    unit: str
    lo: float
    hi: float
    default: Any
    size: int = 1            # 3 = a vector knob (a list of 3 numbers or distributions)
    kind: str = "float"      # float | int | bool
    levels: tuple[str, ...] = ("flight", "model")


# Every condition knob and where it is wired (uamctl.campaign.flight applies each one).
KNOBS: dict[str, Knob] = {
    "seed": Knob("seed of the SITL's random generators (gusts, sensor noise); default: drawn per run", "", 0, 2**31 - 1,
                 None, kind="int"),
    "wind_speed_m_s": Knob("steady wind speed (sitl.physics.plant.Plant.set_wind)", "m/s", 0.0, 20.0, 0.0),
    "wind_direction_deg": Knob("direction the wind blows toward, clockwise from north", "deg", 0.0, 360.0, 0.0),
    "gust_sigma_m_s": Knob("RMS of the turbulent gusts (Gauss-Markov, τ = 2 s, seeded)", "m/s", 0.0, 20.0, 0.0),
    "payload_kg": Knob("point mass on the frame, unknown to the laws (Plant.set_point_mass)", "kg", 0.0, 2.0, 0.0,
                       levels=("flight",)),
    "payload_offset_frd_m": Knob("where that point mass sits, body FRD from the body origin", "m", -0.5, 0.5,
                                 (0.0, 0.0, 0.0), size=3, levels=("flight",)),
    "gripper_payload": Knob("the 0.15 kg payload held in the gripper, unknown to the laws (Plant.attach_payload)", "",
                            0, 1, False, kind="bool"),
    "mass_scale": Knob("truth airframe mass / the laws' nominal (Plant.set_model_error)", "", 0.2, 5.0, 1.0),
    "inertia_scale": Knob("truth airframe inertia / the laws' nominal (Plant.set_model_error)", "", 0.2, 5.0, 1.0),
    "arm_com_error_frd_m": Knob("error of the arm CoM the attitude law's feed-forward is told (needs "
                                "scenario.arm_feedforward = true)", "m", -0.2, 0.2, (0.0, 0.0, 0.0), size=3,
                                levels=("flight",)),
    "sensor_noise_scale": Knob("scale of every σ of the SITL's estimator error (EKF2-like: position 2 cm, attitude "
                               "0.003 rad, ...; sitl.sensors.estimator)", "", 0.0, 10.0, 1.0, levels=("flight",)),
    "estimator_delay_s": Knob("age of the truth the estimate describes (Estimator.set_delay)", "s", 0.0, 1.0, 0.0,
                              levels=("flight",)),
    "link_latency_s": Knob("companion → PX4 setpoint latency (whole companion ticks, 4 ms)", "s", 0.0, 1.0, 0.0,
                           levels=("flight",)),
    "link_loss": Knob("probability a setpoint is lost on the link (PX4 keeps the last one)", "", 0.0, 0.99, 0.0,
                      levels=("flight",)),
    "motor_thrust_loss": Knob("fraction of one motor's thrust lost (Plant.fail_motor)", "", 0.0, 1.0, 0.0,
                              levels=("flight",)),
    "motor_index": Knob("which motor degrades, PX4 order 0 FR, 1 RL, 2 FL, 3 RR", "", 0, 3, 0, kind="int",
                        levels=("flight",)),
}

MISSIONS: dict[str, str] = {
    "square": "position",
    "spiral": "position",
    "attitude-sinusoid": "attitude",
}
LEVELS = ("flight", "model")


@dataclass(frozen=True, slots=True)
class Distribution:
    kind: str                       # fixed | uniform | loguniform | normal | choice | bernoulli
    args: tuple[Any, ...]
    clip: tuple[float, float] | None = None

    def draw(self, rng: np.random.Generator) -> Any:
        k, a = self.kind, self.args
        if k == "fixed":
            return a[0]
        if k == "uniform":
            v: Any = float(rng.uniform(a[0], a[1]))
        elif k == "loguniform":
            v = float(math.exp(rng.uniform(math.log(a[0]), math.log(a[1]))))
        elif k == "normal":
            v = float(rng.normal(a[0], a[1]))
        elif k == "choice":
            v = a[int(rng.integers(0, len(a)))]
        elif k == "bernoulli":
            v = bool(rng.uniform() < a[0])
        else:  # pragma: no cover - parse() admits only the kinds above
            raise ValueError(k)
        if self.clip is not None and isinstance(v, float):
            v = min(max(v, self.clip[0]), self.clip[1])
        return v

    def describe(self) -> str:
        if self.kind == "fixed":
            return repr(self.args[0])
        body = f"{self.kind}({', '.join(repr(x) for x in self.args)})"
        return body + (f" clipped to [{self.clip[0]}, {self.clip[1]}]" if self.clip else "")


def _number(where: str, v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise ConfigError(f"{where}: expected a finite number, got {v!r}")
    return float(v)


def parse_distribution(where: str, raw: Any) -> Distribution:
    if isinstance(raw, bool) or isinstance(raw, (int, float)):
        if not isinstance(raw, bool):
            _number(where, raw)
        return Distribution("fixed", (raw,))
    if not isinstance(raw, Mapping):
        raise ConfigError(f"{where}: expected a number, a bool or a distribution table, got {raw!r}")
    kinds = [k for k in raw if k != "clip"]
    unknown = sorted(set(raw) - {"uniform", "loguniform", "normal", "choice", "bernoulli", "clip"})
    if unknown or len(kinds) != 1:
        raise ConfigError(f"{where}: a distribution is one of uniform, loguniform, normal, choice, bernoulli "
                          f"(plus clip), got keys {sorted(raw)}")
    kind = kinds[0]
    val = raw[kind]
    clip = None
    if "clip" in raw:
        c = raw["clip"]
        if not (isinstance(c, list) and len(c) == 2):
            raise ConfigError(f"{where}.clip: expected [lo, hi]")
        clip = (_number(f"{where}.clip", c[0]), _number(f"{where}.clip", c[1]))
        if clip[0] > clip[1]:
            raise ConfigError(f"{where}.clip: lo > hi")
    if kind == "bernoulli":
        p = _number(f"{where}.bernoulli", val)
        if not 0.0 <= p <= 1.0:
            raise ConfigError(f"{where}.bernoulli: a probability in [0, 1], got {p}")
        return Distribution(kind, (p,))
    if not isinstance(val, list) or not val:
        raise ConfigError(f"{where}.{kind}: expected a list")
    if kind == "choice":
        for x in val:
            if not isinstance(x, bool):
                _number(f"{where}.choice", x)
        return Distribution(kind, tuple(val), clip)
    if len(val) != 2:
        raise ConfigError(f"{where}.{kind}: expected two numbers, got {val!r}")
    a, b = _number(f"{where}.{kind}", val[0]), _number(f"{where}.{kind}", val[1])
    if kind in ("uniform", "loguniform") and not a <= b:
        raise ConfigError(f"{where}.{kind}: lo must be <= hi, got [{a}, {b}]")
    if kind == "loguniform" and a <= 0:
        raise ConfigError(f"{where}.loguniform: bounds must be > 0")
    if kind == "normal" and b < 0:
        raise ConfigError(f"{where}.normal: the standard deviation must be >= 0")
    return Distribution(kind, (a, b), clip)


def _check_value(where: str, knob: Knob, v: Any) -> Any:
    if knob.kind == "bool":
        if isinstance(v, bool) or v in (0, 1):
            return bool(v)
        raise ConfigError(f"{where}: expected true/false, got {v!r}")
    x = _number(where, v)
    if knob.kind == "int":
        if x != int(x):
            raise ConfigError(f"{where}: expected an integer, got {v!r}")
        x = int(x)
    if not knob.lo <= x <= knob.hi:
        raise ConfigError(f"{where}: {x!r} outside {knob.lo:g}..{knob.hi:g} {knob.unit}".rstrip())
    return x


def _range_of(d: Distribution) -> tuple[float, float] | None:
    """The values a distribution can take, where that is bounded (to check against the knob)."""
    if d.kind == "fixed":
        v = d.args[0]
        return (float(v), float(v))
    if d.kind in ("uniform", "loguniform"):
        lo, hi = float(d.args[0]), float(d.args[1])
    elif d.kind == "choice":
        vals = [float(x) for x in d.args]
        lo, hi = min(vals), max(vals)
    elif d.kind == "normal":
        if d.clip is None:
            return None
        lo, hi = d.clip
    else:
        return (0.0, 1.0)
    if d.clip is not None:
        lo, hi = max(lo, d.clip[0]), min(hi, d.clip[1])
    return (lo, hi)


@dataclass(frozen=True, slots=True)
class Condition:
    """A named set of knob distributions; :meth:`sample` draws run ``index``'s values."""

    name: str
    knobs: tuple[tuple[str, Any], ...]   # (knob, Distribution or tuple of 3 Distributions), sorted by name

    def sample(self, campaign_seed: int, index: int) -> dict[str, Any]:
        """Every knob's value for run ``index`` (defaults for the knobs not given). Each knob draws
        from its own generator, seeded by (campaign seed, condition, index, knob), so adding or
        removing one knob leaves the others' draws unchanged."""
        given = dict(self.knobs)
        base = [int(campaign_seed), zlib.crc32(self.name.encode()), int(index)]
        out: dict[str, Any] = {}
        for name in sorted(KNOBS):
            knob = KNOBS[name]
            rng = np.random.default_rng(base + [zlib.crc32(name.encode())])
            d = given.get(name)
            if d is None:
                out[name] = int(rng.integers(0, 2**31 - 1)) if name == "seed" else knob.default
            elif knob.size == 1:
                out[name] = _check_value(f"conditions.{self.name}.{name}", knob, d.draw(rng))
            else:
                out[name] = tuple(_check_value(f"conditions.{self.name}.{name}[{i}]", knob, di.draw(rng))
                                  for i, di in enumerate(d))
        return out

    def describe(self) -> dict[str, str]:
        out = {}
        for name, d in self.knobs:
            out[name] = d.describe() if isinstance(d, Distribution) else "[" + ", ".join(x.describe() for x in d) + "]"
        return out


def parse_condition(name: str, raw: Mapping[str, Any], level: str) -> Condition:
    if not isinstance(raw, Mapping):
        raise ConfigError(f"conditions.{name}: must be a table")
    knobs: list[tuple[str, Any]] = []
    for key in sorted(raw):
        where = f"conditions.{name}.{key}"
        knob = KNOBS.get(key)
        if knob is None:
            raise ConfigError(f"{where}: unknown knob (known: {', '.join(KNOBS)})")
        if level not in knob.levels:
            raise ConfigError(f"{where}: cannot be applied at {level} level (only {', '.join(knob.levels)})")
        if knob.size == 1:
            d: Any = parse_distribution(where, raw[key])
            ds = [d]
        else:
            v = raw[key]
            if not (isinstance(v, list) and len(v) == knob.size):
                raise ConfigError(f"{where}: expected a list of {knob.size} numbers or distributions")
            d = tuple(parse_distribution(f"{where}[{i}]", x) for i, x in enumerate(v))
            ds = list(d)
        for i, di in enumerate(ds):
            r = _range_of(di)
            w = where if knob.size == 1 else f"{where}[{i}]"
            if knob.kind == "bool":
                if di.kind not in ("fixed", "bernoulli", "choice"):
                    raise ConfigError(f"{w}: a bool knob takes true/false, {{bernoulli = p}} or a choice")
                continue
            if knob.kind == "int":
                if di.kind not in ("fixed", "choice"):
                    raise ConfigError(f"{w}: an integer knob takes a number or {{choice = [...]}}")
                for x in di.args:
                    _check_value(w, knob, x)
            if r is None:
                raise ConfigError(f"{w}: a normal distribution needs clip = [lo, hi] within "
                                  f"{knob.lo:g}..{knob.hi:g} {knob.unit}".rstrip())
            if r[0] < knob.lo or r[1] > knob.hi:
                raise ConfigError(f"{w}: values {r[0]:g}..{r[1]:g} leave the knob's range {knob.lo:g}..{knob.hi:g} "
                                  f"{knob.unit}".rstrip())
        knobs.append((key, d))
    cond = Condition(name, tuple(knobs))
    cond.sample(0, 0)  # every draw checked once here, not first in a worker
    return cond


@dataclass(frozen=True, slots=True)
class LawSpec:
    """A law under test: its registry name, the label it is reported under, an optional gains file."""

    law: str
    label: str = ""
    gains_path: str = ""

    def __post_init__(self) -> None:
        if not self.label:
            object.__setattr__(self, "label", self.law)


@dataclass(frozen=True, slots=True)
class Scenario:
    mission: str = "square"
    level: str = "flight"
    duration_s: float = 25.0
    attitude_law: str = "iohtc"
    geofence_m: float = 1.5
    saturation_limit_s: float = 1.0        # motor (allocator) saturation longer than this = a saturation failure
    tilt_limit_deg: float = 90.0           # a tilt beyond this (flipped), a ground contact or a non-finite state = a crash
    initial_offset_ned_m: tuple[float, float, float] = (-0.5, -0.5, 0.5)
    hover_height_m: float = 2.0            # attitude mission: hover height above the ground
    load_kg: float = 0.0                   # attitude mission: a point mass at a rotor's tip (Messaoui 2023: 0.13)
    load_rotor: int = 1
    arm_feedforward: bool = False
    physics_dt_s: float = 0.0005

    @property
    def kind(self) -> str:
        return MISSIONS[self.mission]


_SCENARIO_KEYS = {f for f in Scenario.__dataclass_fields__}


def parse_scenario(raw: Mapping[str, Any], source: str) -> Scenario:
    unknown = sorted(set(raw) - _SCENARIO_KEYS)
    if unknown:
        raise ConfigError(f"{source}: [scenario] unknown key {unknown[0]!r} (known: {', '.join(sorted(_SCENARIO_KEYS))})")
    kw: dict[str, Any] = dict(raw)
    if "initial_offset_ned_m" in kw:
        v = kw["initial_offset_ned_m"]
        if not (isinstance(v, list) and len(v) == 3):
            raise ConfigError(f"{source}: scenario.initial_offset_ned_m: expected [x, y, z]")
        kw["initial_offset_ned_m"] = tuple(_number("scenario.initial_offset_ned_m", x) for x in v)
    sc = Scenario(**kw)
    check_scenario(sc, source)
    return sc


def check_scenario(sc: Scenario, source: str = "scenario") -> None:
    if sc.mission not in MISSIONS:
        raise ConfigError(f"{source}: scenario.mission {sc.mission!r} unknown (known: {', '.join(MISSIONS)})")
    if sc.level not in LEVELS:
        raise ConfigError(f"{source}: scenario.level {sc.level!r} unknown (known: {', '.join(LEVELS)})")
    if sc.level == "model" and sc.kind != "position":
        raise ConfigError(f"{source}: the model level runs the position missions (square, spiral) only")
    for name, lo, hi in (("duration_s", 0.1, 600.0), ("geofence_m", 0.01, 100.0), ("saturation_limit_s", 0.0, 600.0),
                         ("tilt_limit_deg", 1.0, 180.0), ("hover_height_m", 0.5, 50.0), ("load_kg", 0.0, 2.0)):
        v = getattr(sc, name)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (lo <= v <= hi):
            raise ConfigError(f"{source}: scenario.{name} must be within {lo:g}..{hi:g}, got {v!r}")
    if sc.physics_dt_s not in (0.001, 0.0005):
        raise ConfigError(f"{source}: scenario.physics_dt_s must be 0.001 or 0.0005")
    if not 0 <= sc.load_rotor <= 3:
        raise ConfigError(f"{source}: scenario.load_rotor must be 0..3")


@dataclass(frozen=True, slots=True)
class CampaignSpec:
    name: str
    laws: tuple[LawSpec, ...]
    scenario: Scenario
    conditions: tuple[Condition, ...]
    seed: int = 0
    source: str = ""
    notes: tuple[str, ...] = field(default=())

    def fingerprint(self) -> str:
        """What a stored run depends on (not the number of runs, not notes): a resumed campaign
        must match it, so runs of a different campaign are never mixed in."""
        body = {"laws": [asdict(x) for x in self.laws], "scenario": asdict(self.scenario), "seed": self.seed,
                "conditions": [(c.name, c.describe()) for c in self.conditions]}
        return hashlib.sha256(json.dumps(body, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _law_specs(raw: Any, source: str) -> tuple[LawSpec, ...]:
    if not isinstance(raw, list) or not raw:
        raise ConfigError(f"{source}: campaign.laws must be a non-empty list")
    out = []
    for i, item in enumerate(raw):
        if isinstance(item, str):
            out.append(LawSpec(item))
        elif isinstance(item, Mapping):
            unknown = sorted(set(item) - {"law", "label", "gains"})
            if unknown or "law" not in item:
                raise ConfigError(f"{source}: campaign.laws[{i}]: a table with law (and label, gains), got {dict(item)}")
            gains = str(item.get("gains", ""))
            if gains and not Path(gains).is_absolute():
                gains = str((Path(source).parent / gains).resolve()) if source else gains
            out.append(LawSpec(str(item["law"]), str(item.get("label", "")), gains))
        else:
            raise ConfigError(f"{source}: campaign.laws[{i}]: a law name or a table, got {item!r}")
    labels = [x.label for x in out]
    if len(set(labels)) != len(labels):
        raise ConfigError(f"{source}: campaign.laws: labels must be unique, got {labels}")
    return tuple(out)


def check_laws(laws: Sequence[LawSpec], sc: Scenario, source: str) -> None:
    """Each law exists for the mission's kind (and level), and its gains file loads."""
    from uamctl.control.gains import law_entry
    from uamctl.control.registry import ATTITUDE_LAWS, POSITION_LAWS, load_gains_file

    kind = sc.kind
    for x in laws:
        if sc.level == "model":
            from uamctl.control.generalized import GENERALIZED_LAWS

            law_entry(GENERALIZED_LAWS, "model-level", x.law)
            if x.gains_path:
                raise ConfigError(f"{source}: law {x.label}: the model level flies the registry's generalized laws "
                                  "with their default gains; a gains file applies at flight level")
            continue
        law_entry(POSITION_LAWS if kind == "position" else ATTITUDE_LAWS, kind, x.law)
        if x.gains_path:
            load_gains_file(x.gains_path, kind, x.law)
    if kind == "position" and sc.level == "flight":
        law_entry(ATTITUDE_LAWS, "attitude", sc.attitude_law)


def parse_campaign(raw: Mapping[str, Any], source: str) -> CampaignSpec:
    unknown = sorted(set(raw) - {"campaign", "scenario", "conditions"})
    if unknown:
        raise ConfigError(f"{source}: unknown top-level table [{unknown[0]}] (known: campaign, scenario, conditions)")
    c = raw.get("campaign", {})
    if not isinstance(c, Mapping):
        raise ConfigError(f"{source}: [campaign] must be a table")
    unknown = sorted(set(c) - {"name", "laws", "seed", "notes"})
    if unknown:
        raise ConfigError(f"{source}: [campaign] unknown key {unknown[0]!r} (known: name, laws, seed, notes)")
    sc = parse_scenario(raw.get("scenario", {}), source)
    conds_raw = raw.get("conditions", {"default": {}})
    if not isinstance(conds_raw, Mapping) or not conds_raw:
        raise ConfigError(f"{source}: [conditions.NAME] tables are needed (at least one)")
    try:
        conditions = tuple(parse_condition(str(k), v, sc.level) for k, v in conds_raw.items())
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
    for cond in conditions:
        if dict(cond.knobs).get("arm_com_error_frd_m") is not None and not sc.arm_feedforward:
            raise ConfigError(f"{source}: conditions.{cond.name}.arm_com_error_frd_m needs scenario.arm_feedforward = "
                              "true (the laws use the arm's CoM only through that feed-forward)")
    seed = c.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"{source}: campaign.seed must be an integer >= 0")
    laws = _law_specs(c.get("laws"), source)
    check_laws(laws, sc, source)
    notes = c.get("notes", [])
    if not isinstance(notes, list) or not all(isinstance(n, str) for n in notes):
        raise ConfigError(f"{source}: campaign.notes must be a list of strings")
    name = str(c.get("name") or Path(source).stem)
    return CampaignSpec(name, laws, sc, conditions, seed, source, tuple(notes))


def load_campaign_file(path: str | Path) -> CampaignSpec:
    raw, source = load_toml(path, "campaign file")
    return parse_campaign(raw, source)
