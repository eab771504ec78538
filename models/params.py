"""Parameter sets: frozen, validated dataclasses read from TOML (SPEC s.8).

Every physical number the models use lives here, grouped as in the TOML file
(``engine``, ``gas``, ``piston``, ``contact``, ``nes``, ``friction``, ``solver``, ``run``).
Units are SI with angles in degrees; each field's unit is stated once, in
``FIELD_UNITS``, and checked against the unit a TOML entry declares.

The default set ``crf450-estimate`` ships as ``data/crf450-estimate.toml`` inside the
package. A user file is merged over it, so it needs only the values it changes;
``--set group.key=value`` overrides one value after that.

Bad input raises :class:`ParameterError` whose message is one line naming the
offending key and value; the CLI turns it into exit status 2.
"""
from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any, Iterable, Mapping

DEFAULT_SET = "crf450-estimate"


class ParameterError(ValueError):
    """A parameter file, key or value that cannot be used (one-line message)."""


def _f(unit: str, check: str = "positive", doc: str = ""):
    return field(metadata={"unit": unit, "check": check, "doc": doc})


@dataclass(frozen=True)
class Engine:
    bore: float = _f("m", doc="cylinder bore B")
    stroke: float = _f("m", doc="stroke (crank radius r = stroke/2)")
    conrod: float = _f("m", doc="connecting-rod length l")
    rpm: float = _f("rpm", doc="engine speed")
    gravity: float = _f("m/s^2", "nonneg", doc="gravity along -x")
    rod_mass: float = _f("kg", doc="connecting-rod mass (rigid-rod Exudyn option only)")
    rod_inertia: float = _f("kg m^2", doc="connecting-rod inertia about its centre of gravity (rigid-rod option)")
    rod_cg: float = _f("m", doc="rod centre of gravity from the crank pin (rigid-rod option)")

    @property
    def crank_radius(self) -> float:
        return 0.5 * self.stroke

    @property
    def omega(self) -> float:
        """Crank angular speed (rad/s)."""
        return self.rpm * 2.0 * math.pi / 60.0

    @property
    def piston_area(self) -> float:
        return math.pi * self.bore**2 / 4.0

    @property
    def cycle_time(self) -> float:
        """Duration of one four-stroke cycle, 720 deg of crank angle (s)."""
        return 4.0 * math.pi / self.omega


@dataclass(frozen=True)
class Gas:
    compression_ratio: float = _f("-", "gt1")
    gamma: float = _f("-", "gt1", doc="ratio of specific heats")
    q_in: float = _f("J", "nonneg", doc="heat released per cycle")
    theta_start: float = _f("deg", "finite", doc="Wiebe start of combustion (deg, 0 = firing TDC)")
    theta_duration: float = _f("deg", doc="Wiebe burn duration")
    wiebe_a: float = _f("-")
    wiebe_m: float = _f("-")
    p_ivc: float = _f("Pa", doc="pressure at inlet-valve closing (BDC)")
    p_ref: float = _f("Pa", "nonneg", doc="pressure under the piston")


@dataclass(frozen=True)
class Piston:
    m_pis: float = _f("kg")
    m_pin: float = _f("kg")
    i_pis: float = _f("kg m^2", doc="piston inertia about the pin")
    skirt_length: float = _f("m", doc="L_s")
    a: float = _f("m", doc="pin below the skirt top")
    b: float = _f("m", doc="centre of gravity below the skirt top")

    @property
    def mass(self) -> float:
        """m = m_pis + m_pin (kg)."""
        return self.m_pis + self.m_pin


@dataclass(frozen=True)
class Contact:
    clearance: float = _f("m", doc="radial clearance c")
    e_mod: float = _f("Pa", doc="elastic modulus E")
    radius: float = _f("m", doc="Hertz radius R")
    zeta: float = _f("-", "nonneg", doc="contact damping ratio")


@dataclass(frozen=True)
class NES:
    length: float = _f("m", doc="pendulum length L_t")
    mass_ratio: float = _f("%", doc="epsilon = 100 m_t / (m_pis + m_pin)")
    k_t: float = _f("Nm/rad^3", "nonneg", doc="cubic torsion stiffness")
    c_t: float = _f("Nms/rad", "nonneg", doc="linear torsion damping")


@dataclass(frozen=True)
class Friction:
    eta0: float = _f("Pa s")
    alpha: float = _f("1/Pa", "nonneg")
    sigma: float = _f("m")
    tau_e: float = _f("Pa")
    c_pb: float = _f("-", "nonneg")
    gamma_s: float = _f("-", "nonneg")
    width: float = _f("m")
    area: float = _f("m^2")
    radius: float = _f("m")
    roughness_group: float = _f("-")
    slope_ratio: float = _f("-")


@dataclass(frozen=True)
class Solver:
    rtol: float = _f("-", "tol")
    atol: float = _f("m")
    # the design sweep's own tolerance: its runs are read only through multi-cycle
    # statistics, which the convergence study shows unchanged at it (docs/convergence.md)
    sweep_rtol: float = _f("-", "tol", doc="relative tolerance of the design sweep's runs")
    sweep_atol: float = _f("m", doc="absolute tolerance of the design sweep's runs")


@dataclass(frozen=True)
class Run:
    cycles: int = _f("-", "int1")
    stat_cycles: int = _f("-", "int1")
    output_step_deg: float = _f("deg", "divides720")


GROUPS: dict[str, type] = {
    "engine": Engine,
    "gas": Gas,
    "piston": Piston,
    "contact": Contact,
    "nes": NES,
    "friction": Friction,
    "solver": Solver,
    "run": Run,
}

FIELD_UNITS: dict[str, str] = {
    f"{g}.{fl.name}": fl.metadata["unit"] for g, cls in GROUPS.items() for fl in fields(cls)
}


@dataclass(frozen=True)
class ParamInfo:
    """Where a value came from: its unit, source text and whether it is an estimate."""

    unit: str
    source: str
    estimate: bool = False


@dataclass(frozen=True)
class Params:
    """A complete, validated parameter set.

    Attributes are the TOML groups; ``info`` maps ``"group.key"`` to its
    :class:`ParamInfo`. Derive variants with :meth:`with_values` (never mutate).
    """

    engine: Engine
    gas: Gas
    piston: Piston
    contact: Contact
    nes: NES
    friction: Friction
    solver: Solver
    run: Run
    name: str = DEFAULT_SET
    info: Mapping[str, ParamInfo] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        _validate(self)

    # -- derived quantities used by every model (kept here so both backends agree) --
    @property
    def m_t(self) -> float:
        """Pendulum mass m_t = epsilon/100 (m_pis + m_pin) (kg)."""
        return self.nes.mass_ratio / 100.0 * self.piston.mass

    @property
    def k_hertz(self) -> float:
        """k_H = 4/3 E sqrt(R) (N/m^1.5)."""
        return 4.0 / 3.0 * self.contact.e_mod * math.sqrt(self.contact.radius)

    @property
    def c_hertz0(self) -> float:
        """c_H(d) = c_hertz0 * d**0.25 with c_hertz0 = 2 zeta sqrt(1.5 k_H (m_pis+m_pin))."""
        return 2.0 * self.contact.zeta * math.sqrt(1.5 * self.k_hertz * self.piston.mass)

    def get(self, key: str) -> Any:
        group, name = _split_key(key)
        return getattr(getattr(self, group), name)

    def with_values(self, values: Mapping[str, Any] | None = None, source: str = "override", **kw) -> "Params":
        """A copy with ``{"group.key": value}`` replaced (validated)."""
        values = dict(values or {})
        values.update({k.replace("__", "."): v for k, v in kw.items()})
        groups = {g: getattr(self, g) for g in GROUPS}
        info = dict(self.info)
        for key, value in values.items():
            group, name = _split_key(key)
            groups[group] = replace(groups[group], **{name: _coerce(key, value)})
            info[key] = ParamInfo(FIELD_UNITS[key], source)
        return Params(**groups, name=self.name, info=info)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested plain dict ``{group: {key: value}}`` (JSON-serialisable)."""
        return {g: dataclasses.asdict(getattr(self, g)) for g in GROUPS}

    def flat(self) -> dict[str, Any]:
        return {f"{g}.{k}": v for g, d in self.to_dict().items() for k, v in d.items()}


def _split_key(key: str) -> tuple[str, str]:
    parts = key.split(".")
    if len(parts) != 2 or parts[0] not in GROUPS:
        raise ParameterError(f"unknown parameter {key!r} (groups: {', '.join(GROUPS)})")
    group, name = parts
    if name not in {f.name for f in fields(GROUPS[group])}:
        raise ParameterError(f"unknown parameter {key!r}")
    return group, name


def _coerce(key: str, value: Any) -> Any:
    """Turn a TOML or command-line value into the field's type."""
    group, name = _split_key(key)
    check = next(f for f in fields(GROUPS[group]) if f.name == name).metadata["check"]
    if isinstance(value, bool):
        raise ParameterError(f"{key} = {value!r}: expected a number")
    if isinstance(value, str):
        try:
            value = float(value.strip())
        except ValueError:
            raise ParameterError(f"{key} = {value!r}: not a number") from None
    if not isinstance(value, (int, float)):
        raise ParameterError(f"{key} = {value!r}: expected a number")
    if check == "int1":
        if not math.isfinite(value) or value != int(value):
            raise ParameterError(f"{key} = {value!r}: expected a whole number")
        return int(value)
    return float(value)


def _check_value(key: str, check: str, v: Any) -> None:
    if isinstance(v, float) and not math.isfinite(v):
        raise ParameterError(f"{key} = {v!r}: must be finite")
    bad = {
        "positive": lambda: v <= 0,
        "nonneg": lambda: v < 0,
        "finite": lambda: False,
        "gt1": lambda: v <= 1,
        "tol": lambda: not (0 < v < 1),
        "int1": lambda: v < 1,
        "divides720": lambda: v <= 0 or v > 1.0 or abs(720.0 / v - round(720.0 / v)) > 1e-9,
    }[check]()
    if bad:
        need = {
            "positive": "must be > 0",
            "nonneg": "must be >= 0",
            "gt1": "must be > 1",
            "tol": "must lie in (0, 1)",
            "int1": "must be a whole number >= 1",
            "divides720": "must be <= 1 deg and divide 720 deg",
        }[check]
        raise ParameterError(f"{key} = {v!r}: {need}")


def _validate(p: Params) -> None:
    for g, cls in GROUPS.items():
        obj = getattr(p, g)
        if not isinstance(obj, cls):
            raise ParameterError(f"group {g!r} has the wrong type")
        for fl in fields(cls):
            _check_value(f"{g}.{fl.name}", fl.metadata["check"], getattr(obj, fl.name))
    pis = p.piston
    if not pis.a < pis.skirt_length:
        raise ParameterError(f"piston.a = {pis.a!r}: the pin must lie on the skirt (0 < a < skirt_length = {pis.skirt_length!r})")
    if not pis.b < pis.skirt_length:
        raise ParameterError(f"piston.b = {pis.b!r}: the centre of gravity must lie on the skirt (0 < b < skirt_length = {pis.skirt_length!r})")
    if not p.engine.rod_cg < p.engine.conrod:
        raise ParameterError(f"engine.rod_cg = {p.engine.rod_cg!r}: must lie on the rod (< conrod = {p.engine.conrod!r})")
    if not p.engine.conrod > p.engine.crank_radius:
        raise ParameterError(f"engine.conrod = {p.engine.conrod!r}: must exceed the crank radius stroke/2 = {p.engine.crank_radius!r}")


# --------------------------------------------------------------------------- loading

def _read_toml(path: Path) -> dict:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParameterError(f"cannot read parameter file {str(path)!r}: {exc.strerror}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"malformed TOML in {str(path)!r}: {exc}") from None


def _entries(doc: dict, origin: str) -> Iterable[tuple[str, Any, ParamInfo | None]]:
    """Yield ``(key, value, info)`` for every entry of a parsed parameter document."""
    for group, body in doc.items():
        if group == "name":
            continue
        if group not in GROUPS:
            raise ParameterError(f"unknown parameter group {group!r} in {origin}")
        if not isinstance(body, dict):
            raise ParameterError(f"{group} in {origin} must be a table")
        for name, entry in body.items():
            key = f"{group}.{name}"
            _split_key(key)
            info = None
            if isinstance(entry, dict):
                extra = set(entry) - {"value", "unit", "source", "estimate"}
                if extra or "value" not in entry:
                    raise ParameterError(f"{key} in {origin}: an entry table needs 'value' and may have only unit, source, estimate (got {sorted(entry)})")
                unit = entry.get("unit", FIELD_UNITS[key])
                if unit != FIELD_UNITS[key]:
                    raise ParameterError(f"{key} in {origin}: unit {unit!r} given, expected {FIELD_UNITS[key]!r}")
                info = ParamInfo(FIELD_UNITS[key], str(entry.get("source", origin)), bool(entry.get("estimate", False)))
                entry = entry["value"]
            yield key, entry, info


def default_param_file() -> Path:
    return Path(str(resources.files("pistones.models").joinpath(f"data/{DEFAULT_SET}.toml")))


def parse_overrides(items: Iterable[str]) -> dict[str, str]:
    """Parse ``["group.key=value", ...]`` from ``--set`` options."""
    out = {}
    for item in items:
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected group.key=value")
        key, value = item.split("=", 1)
        key = key.strip()
        _split_key(key)
        out[key] = value
    return out


def load_params(path: str | Path | None = None, overrides: Mapping[str, Any] | Iterable[str] = ()) -> Params:
    """Read the default set, merge ``path`` over it, then apply ``overrides``.

    Parameters
    ----------
    path : str or Path, optional
        A TOML parameter file (full or partial). Default: only the shipped set.
    overrides : mapping ``{"group.key": value}`` or iterable of ``"group.key=value"``
    """
    base_doc = _read_toml(default_param_file())
    values: dict[str, Any] = {}
    info: dict[str, ParamInfo] = {}
    for key, value, inf in _entries(base_doc, DEFAULT_SET):
        values[key] = value
        info[key] = inf or ParamInfo(FIELD_UNITS[key], DEFAULT_SET)
    name = base_doc.get("name", DEFAULT_SET)
    if path is not None:
        path = Path(path)
        doc = _read_toml(path)
        for key, value, inf in _entries(doc, path.name):
            values[key] = value
            info[key] = inf or ParamInfo(FIELD_UNITS[key], f"file {path.name}")
        name = str(doc.get("name", path.stem))
    if not isinstance(overrides, Mapping):
        overrides = parse_overrides(overrides)
    for key, value in overrides.items():
        _split_key(key)
        values[key] = value
        info[key] = ParamInfo(FIELD_UNITS[key], "--set")
    missing = [k for k in FIELD_UNITS if k not in values]
    if missing:
        raise ParameterError(f"parameter set lacks {missing[0]!r}")
    groups = {}
    for g, cls in GROUPS.items():
        kwargs = {fl.name: _coerce(f"{g}.{fl.name}", values[f"{g}.{fl.name}"]) for fl in fields(cls)}
        groups[g] = cls(**kwargs)
    return Params(**groups, name=name, info=info)


def default_params() -> Params:
    """The shipped ``crf450-estimate`` set."""
    return load_params()
