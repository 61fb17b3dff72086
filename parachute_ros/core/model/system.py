"""System description (YAML) of a canopy-store system and its derived model parameters.

Geometry convention (docs/model.md §1): every axial position is measured along the symmetry
axis, positive from the canopy towards the store. Positions in the file are measured from the
centre of the canopy mouth (skirt) plane; the model origin O sits ``origin_m`` below that point
(any value gives the same dynamics, which the tests check). Derived z_s, z_c, z_a are measured
from O.

Derived quantities (all SI):

* A = pi D^2 / 4 (reference area, nominal diameter D), Vol = pi D^3 / 12, I_f = pi rho D^2 Vol / 16
  (the paper's normalisations);
* store axial position z_store = sqrt(L^2 - (D_mouth/2)^2) + store.offset_m (lines of length L
  from the skirt to a confluence point on the axis, store CG ``offset_m`` below it);
* lines: mass at mid-length between skirt and confluence, slender-rod inertia;
* canopy: point mass at ``mass_centroid_offset_m`` (default -D/4, the centroid of a thin
  hemispherical shell of radius D/2 above its mouth plane) with its own inertia
  (default 5/12 m_c (D/2)^2, thin hemispherical shell about a transverse axis through its
  centroid);
* m, z_s and Iyy (about the centre of mass) by summing the three parts with parallel axes;
* roll inertia I_zz about the axis (the 3-D model, :attr:`System.izz`): canopy
  ``roll_inertia_kg_m2`` (default 2/3 m_c (D/2)^2), lines m_l r_mouth^2 / 3, store
  ``roll_inertia_kg_m2`` (default its transverse ``inertia_kg_m2``); ``canopy.roll_damping``
  (C_lp, default 0) is the 3-D model's roll damping;
* a11 = k11 rho Vol, a33 = k33 rho Vol, a55 = k55 I_f, a15 = a11 z_a;
* V0 = sqrt(2 m g / (rho A CT(alpha_trim))) at the trim angle (alpha = 0 unless the canopy trims
  elsewhere, see :mod:`parachute_ros.core.stability.margins`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from parachute_ros.core.errors import ConfigError
from parachute_ros.core.model import atmosphere
from parachute_ros.core.model.apparent_mass import ApparentMassModel, apparent_mass_from_config
from parachute_ros.core.model.tables import CoefficientTable, check_increasing, read_csv_columns
from parachute_ros.core.model.tables import _as_vector as _as_list
from parachute_ros.core.paths import resolve
from parachute_ros.core.validate import Section, read_yaml, set_dotted

CANOPY_TYPES = (
    "hemispherical",
    "flat_circular",
    "cruciform",
    "ringslot",
    "ribbon",
    "conical",
    "guide_surface",
    "custom",
)


@dataclass(frozen=True)
class Canopy:
    type: str
    diameter_m: float  # nominal (reference) diameter D, m
    mass_kg: float
    mouth_diameter_m: float  # skirt diameter used for the line geometry, m
    cp_offset_m: float  # z_c below the mouth-plane centre, m
    apparent_mass_offset_m: float  # z_a below the mouth-plane centre, m
    mass_centroid_offset_m: float  # canopy mass centroid below the mouth-plane centre, m
    inertia_kg_m2: float  # about the canopy's own centroid, transverse axis, kg m^2
    porosity: float | None  # geometric porosity, fraction of the nominal area
    cn: CoefficientTable  # CN(alpha [rad]), odd
    ct: CoefficientTable  # CT(alpha [rad]), even
    source: str  # provenance of the aerodynamic tables
    roll_inertia_kg_m2: float = 0.0  # about the symmetry axis, kg m^2 (3-D model)
    roll_damping: float = 0.0  # C_lp >= 0: roll moment -C_lp q_bar A D (r D / 2V) (3-D model)


@dataclass(frozen=True)
class Store:
    mass_kg: float
    inertia_kg_m2: float  # Iyy about the store's own CG, kg m^2
    offset_m: float  # store CG below the confluence point, m
    drag_area_m2: float  # CdS of the store, m^2 (0: not modelled)
    roll_inertia_kg_m2: float = 0.0  # about the symmetry axis through its CG, kg m^2 (3-D model)


@dataclass(frozen=True)
class Imu:
    position_m: tuple[float, float, float]  # IMU origin relative to store CG, store FLU frame, m
    mounting_rpy_deg: tuple[float, float, float]  # sensor frame w.r.t. store FLU, roll-pitch-yaw


@dataclass(frozen=True)
class System:
    """A validated system description. Build it with :func:`load_system`."""

    name: str
    canopy: Canopy
    line_length_m: float
    line_mass_kg: float
    store: Store
    apparent_mass: ApparentMassModel
    time_lag_s: float
    origin_m: float
    gravity_mps2: float
    imu: Imu
    raw: dict[str, Any] = field(compare=False, repr=False)

    # ---- geometry, measured from the model origin O (positive towards the store) ------------
    @property
    def area_m2(self) -> float:
        return math.pi * self.canopy.diameter_m**2 / 4.0

    @property
    def volume_m3(self) -> float:
        return math.pi * self.canopy.diameter_m**3 / 12.0

    @property
    def confluence_m(self) -> float:
        r = self.canopy.mouth_diameter_m / 2.0
        return math.sqrt(self.line_length_m**2 - r**2)

    @property
    def z_store(self) -> float:
        return self.confluence_m + self.store.offset_m - self.origin_m

    @property
    def z_c(self) -> float:
        return self.canopy.cp_offset_m - self.origin_m

    @property
    def z_a(self) -> float:
        return self.canopy.apparent_mass_offset_m - self.origin_m

    def _parts(self) -> list[tuple[float, float, float]]:
        """(mass, axial position from O, own inertia) of canopy, lines and store."""
        c = self.canopy
        lc = self.confluence_m
        lines_inertia = self.line_mass_kg * lc**2 / 12.0
        return [
            (c.mass_kg, c.mass_centroid_offset_m - self.origin_m, c.inertia_kg_m2),
            (self.line_mass_kg, lc / 2.0 - self.origin_m, lines_inertia),
            (self.store.mass_kg, self.z_store, self.store.inertia_kg_m2),
        ]

    @property
    def mass_kg(self) -> float:
        return sum(p[0] for p in self._parts())

    @property
    def z_s(self) -> float:
        return sum(p[0] * p[1] for p in self._parts()) / self.mass_kg

    @property
    def iyy_cm(self) -> float:
        zs = self.z_s
        return sum(p[2] + p[0] * (p[1] - zs) ** 2 for p in self._parts())

    @property
    def izz(self) -> float:
        """Roll inertia about the symmetry axis (kg m^2): canopy + lines + store (3-D model).

        Every part's centre of mass lies on the axis, so the parts add without parallel-axis terms:
        the canopy's ``roll_inertia_kg_m2`` (default 2/3 m_c (D/2)^2, a thin hemispherical shell
        about its axis), the lines as straight rods from the skirt radius r to the axis
        (m_lines r^2 / 3) and the store's ``roll_inertia_kg_m2`` (default its transverse inertia,
        a store with equal principal moments).
        """
        r = self.canopy.mouth_diameter_m / 2.0
        return self.canopy.roll_inertia_kg_m2 + self.line_mass_kg * r * r / 3.0 + self.store.roll_inertia_kg_m2

    def with_origin(self, origin_m: float) -> System:
        """The same physical system described from another origin on the axis."""
        return replace(self, origin_m=origin_m)

    def derived(self, *, altitude_m: float = 0.0, alpha_rad: float = 0.0) -> Derived:
        """Derived model parameters at ``altitude_m`` (m MSL) for trim angle ``alpha_rad``."""
        rho = float(atmosphere.density(altitude_m))
        k11, k33, k55 = self.apparent_mass.reference_coefficients()
        vol = self.volume_m3
        i_f = math.pi * rho * self.canopy.diameter_m**2 * vol / 16.0
        a11, a33, a55 = k11 * rho * vol, k33 * rho * vol, k55 * i_f
        m, zs = self.mass_kg, self.z_s
        za, zc = self.z_a, self.z_c
        ct0 = float(self.canopy.ct(alpha_rad))
        if ct0 <= 0:
            raise ConfigError(f"canopy.aero.CT: CT({math.degrees(alpha_rad):.2f} deg) = {ct0!r} must be > 0")
        a = self.area_m2
        g = self.gravity_mps2
        v0 = math.sqrt(2.0 * m * g / (rho * a * ct0))
        return Derived(
            m=m, Iyy=self.iyy_cm, z_s=zs, z_c=zc, z_a=za, z_store=self.z_store,
            a11=a11, a33=a33, a55=a55, a15=a11 * za,
            S=m * zs + a11 * za, I_O=self.iyy_cm + m * zs**2 + a11 * za**2 + a55,
            rho=rho, A=a, Vol=vol, I_f=i_f, D=self.canopy.diameter_m,
            CT0=ct0, CN_alpha=float(self.canopy.cn.derivative(alpha_rad)),
            V0=v0, g=g, L=self.line_length_m, k11=k11, k33=k33, k55=k55,
            altitude_m=float(altitude_m),
        )


@dataclass(frozen=True)
class Derived:
    """Derived parameters (SI). z_* from the model origin, Iyy about the CM, a55 about z_a."""

    m: float
    Iyy: float
    z_s: float
    z_c: float
    z_a: float
    z_store: float
    a11: float
    a33: float
    a55: float
    a15: float
    S: float
    I_O: float
    rho: float
    A: float
    Vol: float
    I_f: float
    D: float
    CT0: float
    CN_alpha: float
    V0: float
    g: float
    L: float
    k11: float
    k33: float
    k55: float
    altitude_m: float

    def as_dict(self) -> dict[str, float]:
        return {k: float(v) for k, v in self.__dict__.items()}


# ---- loading -------------------------------------------------------------------------------


def _parse_override(text: str) -> tuple[str, Any]:
    if "=" not in text:
        raise ConfigError(f"override {text!r}: expected dotted.key=value, e.g. store.mass_kg=80")
    key, value = text.split("=", 1)
    return key.strip(), yaml.safe_load(value)


def _merge(base: dict[str, Any], top: dict[str, Any]) -> dict[str, Any]:
    """``top`` over ``base``, section by section; every section of the result is a new mapping
    (overrides set into it leave ``base`` and ``top`` as they are: a System's ``raw`` is shared)."""
    out = dict(base)
    for k, v in top.items():
        out[k] = _merge(out[k] if isinstance(out.get(k), dict) else {}, v) if isinstance(v, dict) else v
    return out


def load_system(
    source: str | Path | dict[str, Any], *, overrides: list[str] | dict[str, Any] | None = None
) -> System:
    """Load and validate a system from a YAML path, a preset name or a mapping.

    ``overrides`` are ``dotted.key=value`` strings (as on the command line) or a mapping of
    dotted keys to values, applied before validation.
    """
    base_dir = Path.cwd()
    if isinstance(source, dict):
        data: dict[str, Any] = _merge({}, source)
    else:
        path = resolve(source, "systems")
        base_dir = path.parent
        data = read_yaml(path)
        if isinstance(data, dict) and "phases" in data and "canopy" not in data:
            phases = data["phases"] if isinstance(data["phases"], dict) else {}
            listed = ", ".join(f"{k}: {v}" for k, v in phases.items())
            first = next(iter(phases.values()), "FILE")
            raise ConfigError(f"{path}: a phases file (one system per flight phase: {listed}); this needs one "
                              f"system: give one of them (--system {first}); `estimate` and `stability` take "
                              "the phases file and run every phase")
    items = overrides.items() if isinstance(overrides, dict) else map(_parse_override, overrides or [])
    for key, value in items:
        set_dotted(data, key, value)
    return _build(data, base_dir)


def _load_aero(sec: Section, base_dir: Path) -> tuple[CoefficientTable, CoefficientTable]:
    if sec.has("file"):
        path = Path(sec.string("file"))
        path = path if path.is_absolute() else base_dir / path
        if path.suffix.lower() == ".csv":
            cols = read_csv_columns(path, ("alpha_deg", "CN", "CT"))
        else:
            doc = Section(read_yaml(path).get("aero", read_yaml(path)), str(path))
            cols = {k: np.asarray(doc.raw(k), dtype=float) for k in ("alpha_deg", "CN", "CT")}
        alpha, cn, ct = cols["alpha_deg"], cols["CN"], cols["CT"]
    else:
        alpha, cn, ct = sec.raw("alpha_deg"), sec.raw("CN"), sec.raw("CT")
    sec.finish()
    alpha_deg = _as_list(alpha, sec.key("alpha_deg"))
    check_increasing(alpha_deg, sec.key("alpha_deg"))
    if alpha_deg[0] < 0.0 or alpha_deg[-1] > 180.0:
        raise ConfigError(f"{sec.key('alpha_deg')}: must lie within [0, 180] deg, got {alpha_deg.tolist()!r}")
    alpha_rad = np.radians(alpha_deg)
    cn_t = CoefficientTable.from_samples(alpha_rad, cn, name=sec.key("CN"), symmetry="odd")
    ct_t = CoefficientTable.from_samples(alpha_rad, ct, name=sec.key("CT"), symmetry="even")
    if np.any(ct_t.y <= 0):
        raise ConfigError(f"{sec.key('CT')}: tangential force coefficients must be > 0, got {ct!r}")
    return cn_t, ct_t


def _build(data: dict[str, Any], base_dir: Path) -> System:
    top = Section(data, "")
    name = top.string("name", "system")
    top.string("description", "")
    c_sec_raw = top.raw("canopy")
    if not isinstance(c_sec_raw, dict):
        raise ConfigError(f"canopy: expected a mapping, got {c_sec_raw!r}")
    if "preset" in c_sec_raw:
        preset = c_sec_raw["preset"]
        if not isinstance(preset, str):
            raise ConfigError(f"canopy.preset: must be a preset name or path, got {preset!r}")
        preset_data = read_yaml(resolve(preset, "canopies"))
        own = {k: v for k, v in c_sec_raw.items() if k != "preset"}
        if isinstance(own.get("aero"), dict) and "file" in own["aero"]:
            preset_data = {k: v for k, v in preset_data.items() if k != "aero"}  # replace, not merge
        c_sec_raw = _merge(preset_data, own)
    c = Section(c_sec_raw, "canopy")
    ctype = c.string("type", choices=CANOPY_TYPES)
    d = c.number("diameter_m", minimum=0.0, exclusive=True)
    mouth = c.number("mouth_diameter_m", d, minimum=0.0, exclusive=True)
    cp = c.number("cp_offset_m", 0.0)
    canopy_mass = c.number("mass_kg", minimum=0.0)
    cn, ct = _load_aero(c.section("aero", required=True), base_dir)
    canopy = Canopy(
        type=ctype, diameter_m=d, mass_kg=canopy_mass, mouth_diameter_m=mouth, cp_offset_m=cp,
        apparent_mass_offset_m=c.number("apparent_mass_offset_m", cp),
        mass_centroid_offset_m=c.number("mass_centroid_offset_m", -d / 4.0),
        inertia_kg_m2=c.number("inertia_kg_m2", 5.0 / 12.0 * canopy_mass * (d / 2.0) ** 2, minimum=0.0),
        porosity=c.optional_number("porosity", minimum=0.0, maximum=1.0),
        cn=cn, ct=ct, source=c.string("source", "unspecified"),
        roll_inertia_kg_m2=c.number("roll_inertia_kg_m2", 2.0 / 3.0 * canopy_mass * (d / 2.0) ** 2,
                                    minimum=0.0),
        roll_damping=c.number("roll_damping", 0.0, minimum=0.0),
    )
    c.finish()

    lines = top.section("lines", required=True)
    length = lines.number("length_m", minimum=0.0, exclusive=True)
    if length <= mouth / 2.0:
        raise ConfigError(
            f"lines.length_m: {length!r} m must exceed the mouth radius {mouth / 2.0:g} m "
            "(the lines run from the skirt to a confluence point on the axis)"
        )
    line_mass = lines.number("mass_kg", 0.0, minimum=0.0)
    lines.finish()

    s = top.section("store", required=True)
    store_iyy = s.number("inertia_kg_m2", 0.0, minimum=0.0)
    store = Store(
        mass_kg=s.number("mass_kg", minimum=0.0, exclusive=True),
        inertia_kg_m2=store_iyy,
        offset_m=s.number("offset_m", 0.0),
        drag_area_m2=s.number("drag_area_m2", 0.0, minimum=0.0),
        roll_inertia_kg_m2=s.number("roll_inertia_kg_m2", store_iyy, minimum=0.0),
    )
    s.finish()

    am = apparent_mass_from_config(top.section("apparent_mass"), base_dir)

    lag = top.section("time_lag")
    tau = lag.number("tau_s", 0.0, minimum=0.0, maximum=5.0)
    lag.finish()

    imu_sec = top.section("imu")
    imu = Imu(
        position_m=imu_sec.vector("position_m", 3, [0.0, 0.0, 0.0]),  # type: ignore[arg-type]
        mounting_rpy_deg=imu_sec.vector("mounting_rpy_deg", 3, [0.0, 0.0, 0.0]),  # type: ignore[arg-type]
    )
    imu_sec.finish()

    system = System(
        name=name, canopy=canopy, line_length_m=length, line_mass_kg=line_mass, store=store,
        apparent_mass=am, time_lag_s=tau, origin_m=top.number("origin_m", 0.0),
        gravity_mps2=top.number("gravity_mps2", atmosphere.G0, minimum=0.0, exclusive=True),
        imu=imu, raw=data,
    )
    top.finish()
    return system
