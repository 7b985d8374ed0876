"""Scenario schema: strict, typed, with physical ranges (see docs/model.md).

Every model choice is an option here with a documented default; unknown keys are
errors (``extra="forbid"``), so a misspelt key never passes silently.
"""

from __future__ import annotations

import math
import os
from typing import Annotated, ClassVar, Literal

from pydantic import Field, field_validator, model_validator

from taichi_chaff.scenario.base import Strict as _Strict
from taichi_chaff.scenario.base import unit as _unit
from taichi_chaff.scenario.cameras import Burn, Camera, Scene
from taichi_chaff.scenario.signature import CarrierSignature
from taichi_chaff.scenario.uncertainty import Uncertainty

Vec3 = tuple[float, float, float]
PosFloat = Annotated[float, Field(gt=0)]
NonNeg = Annotated[float, Field(ge=0)]


class Chaff(_Strict):
    count: Annotated[int, Field(ge=1, le=50_000_000, strict=True)] = 1000
    side_a_m: Annotated[float, Field(gt=0, le=1)] = 0.025  # along nl (docs/model.md, "Frames and state")
    side_b_m: Annotated[float, Field(gt=0, le=1)] = 0.030  # along nh = z_b
    thickness_m: Annotated[float, Field(gt=0, le=0.01)] = 1.0e-4  # sec. 5.2
    density_kg_m3: Annotated[float, Field(gt=0, le=25_000)] = 7800.0  # steel-like foil

    @property
    def mass_kg(self) -> float:
        return self.density_kg_m3 * self.thickness_m * self.side_a_m * self.side_b_m


class AtmosphereSection(_Strict):
    altitude_m: Annotated[float, Field(ge=-500, le=20_000)] = 0.0
    temperature_offset_k: Annotated[float, Field(ge=-80, le=80)] = 0.0
    wind_m_s: Vec3 = (0.0, 0.0, 0.0)


class Wake(_Strict):
    """The carrier's far wake as an air velocity that every aerodynamic term sees
    (docs/model.md, "The carrier's wake"). Off unless a drag is given: the paper does not
    give the sled's."""

    ONE_OF: ClassVar = (("drag_area_m2", "drag_n"),)  # one replaces the other in an overlay
    enabled: bool = False
    drag_area_m2: Annotated[float, Field(gt=0, le=1000, description=(
        "C_D A of the carrier, m^2 (or drag_n)"))] | None = None
    drag_n: Annotated[float, Field(gt=0, le=1e7, description=(
        "the carrier's drag at its speed, N (or drag_area_m2)"))] | None = None
    axis_height_m: Annotated[float, Field(ge=-1e4, le=1e4, description=(
        "height of the wake's axis; null: the launcher's"))] | None = None
    spreading_rate: Annotated[float, Field(gt=0, le=2, description=(
        "S = (U / u_s) d r_1/2 / ds of the axisymmetric far wake: 0.51, Pope 2000, "
        "Table 5.3"))] = 0.51

    @model_validator(mode="after")
    def _one_drag(self):
        if self.drag_area_m2 is not None and self.drag_n is not None:
            raise ValueError("give one of drag_area_m2 or drag_n")
        if self.enabled and self.drag_area_m2 is None and self.drag_n is None:
            raise ValueError("enabled needs the carrier's drag_area_m2 or drag_n")
        return self


class Carrier(_Strict):
    ONE_OF: ClassVar = (("mach", "speed_m_s"),)  # one replaces the other in an overlay
    mach: Annotated[float, Field(ge=0, le=3)] | None = None
    speed_m_s: Annotated[float, Field(ge=0, le=1500)] | None = None
    direction: Vec3 = (1.0, 0.0, 0.0)
    wake: Wake = Wake()
    signature: CarrierSignature = CarrierSignature()  # in the rendered frames

    @field_validator("direction")
    @classmethod
    def _dir(cls, v):
        return _unit(v, "direction")

    @model_validator(mode="after")
    def _one_speed(self):
        if (self.mach is None) == (self.speed_m_s is None):
            raise ValueError("give exactly one of mach or speed_m_s")
        return self


class Attitude(_Strict):
    """Initial pitch, track and roll angles of eqs. (3)-(5), drawn per chaff (sec. 4)."""

    distribution: Literal["uniform", "fixed"] = "uniform"
    pitch_deg: tuple[float, float] = (-90.0, 90.0)
    yaw_deg: tuple[float, float] = (-90.0, 90.0)
    roll_deg: tuple[float, float] = (-90.0, 90.0)
    frame: Literal["ground", "tube"] = "tube"  # axes the angles are taken in (docs/model.md)

    @field_validator("pitch_deg", "yaw_deg", "roll_deg")
    @classmethod
    def _range(cls, v):
        if not (-360 <= v[0] <= v[1] <= 360):
            raise ValueError("must be [low, high] with -360 <= low <= high <= 360")
        return v


class Launcher(_Strict):
    position_m: Vec3 = (0.0, 1.5, 0.0)
    direction: Vec3 = (0.0, 1.0, 0.0)
    speed_m_s: Annotated[float, Field(ge=0, le=500)] = 25.0
    speed_dispersion_m_s: Annotated[float, Field(ge=0, le=100)] = 1.0
    stack_spacing_m: Annotated[float, Field(ge=0, le=1)] = 1.0e-4
    attitude: Attitude = Attitude()
    omega_rad_s: Vec3 = (0.0, 0.0, 0.0)  # mean, body frame
    omega_dispersion_rad_s: Annotated[float, Field(ge=0, le=1e5)] = 0.0

    @field_validator("direction")
    @classmethod
    def _dir(cls, v):
        return _unit(v, "direction")


class Packets(_Strict):
    """The launch stack as packets of foils that fly as bricks and shed foils from their
    exposed faces (docs/model.md, "Packets"); on in the shipped sled_0p7ma_packets."""

    enabled: bool = False
    foils_per_packet: Annotated[int, Field(ge=2, le=50_000_000, strict=True, description=(
        "foils of each packet, in stack order; null: the whole stack is one packet"))] | None = None
    cd_end: Annotated[float, Field(gt=0, le=3, description=(
        "drag coefficient of the end faces (a x b) in flow normal to them: 1.05, a block "
        "face-on (Hoerner 1965, ch. 3)"))] = 1.05
    cd_side: Annotated[float, Field(gt=0, le=3, description=(
        "drag coefficient of the side faces in flow normal to them: 1.2, a rectangular "
        "prism of finite length across the flow (Hoerner 1965, ch. 3)"))] = 1.2
    face_cp: Annotated[float, Field(ge=-3, lt=0, description=(
        "pressure coefficient on an exposed face, which pulls its outer foil off: -0.5, "
        "separated-flow suction (docs/model.md, 'Packets')"))] = -0.5
    release_chords: Annotated[float, Field(gt=0, le=100, description=(
        "distance an outer foil moves before it is free and uncovers the next, in chords "
        "sqrt(a b)"))] = 1.0


class Aero(_Strict):
    """Aerodynamic forces and moments: the coefficient table (docs/aero_table.md), the
    centre-of-pressure arm and the damping moment (docs/model.md)."""

    # aero.preset: a named set of the options below (docs/model.md, "Presets"); an option
    # given beside the preset overrides it.
    PRESETS: ClassVar[dict[str, dict]] = {
        # the calibration that reproduces the paper's simulated clouds (docs/validation.md)
        "paper": dict(model="paper", cp_arm="reversed", damping="strip", damping_scale=3000.0),
        # the quasi-steady plate model with its cited coefficients, nothing fitted; the
        # strip damping in still air, as the free-fall experiments ask (docs/plates.md)
        "physical": dict(model="quasi_steady", cp_arm="physical", damping="strip",
                         damping_scale=1.0, stream_damping=False),
    }
    preset: Annotated[Literal["paper", "physical"] | None, Field(
        description="named set of the model options (docs/model.md, 'Presets')")] = None
    model: Annotated[Literal["paper", "quasi_steady"], Field(description=(
        "paper: sec. 2 of the paper; quasi_steady: the plate model of docs/model.md "
        "(rotational lift, added mass, damping in the free stream)"))] = "paper"
    rotational_lift_cr: Annotated[float, Field(ge=0, le=10, description=(
        "C_R of the circulation due to rotation (quasi_steady): pi, thin-airfoil theory "
        "and Andersen, Pesavento & Wang 2005"))] = math.pi
    added_mass: Annotated[bool, Field(description=(
        "added mass and inertia of the plate (quasi_steady): Lamb's disk of equal area"))] = True
    stream_damping: Annotated[bool, Field(description=(
        "strip damping with the free stream's normal speed (quasi_steady); false: in still "
        "air, eq. (19)"))] = True
    spin_friction: Annotated[bool, Field(description=(
        "skin friction on the spin about the normal (quasi_steady): Blasius in the "
        "crossflow, von Karman's rotating disk"))] = True
    enabled: bool = True
    table: Annotated[str | None, Field(
        description="CSV in the schema of docs/aero_table.md; null: the default table")] = None
    mach_scaling: Annotated[Literal["none", "prandtl_glauert"], Field(
        description="Mach dependence of the constructed default table")] = "none"
    # Constants of the constructed default table (docs/aero_table.md, "The shipped default")
    cx0: Annotated[float, Field(ge=0, le=0.1, description=(
        "cx at zero incidence: skin friction plus edge drag (an estimate, "
        "docs/aero_table.md)"))] = 0.010
    alpha_stall_deg: Annotated[float, Field(gt=30, lt=45, description=(
        "stall angle (wind tunnel, paper text)"))] = 32.5
    cy_max: Annotated[float, Field(gt=0, le=5, description=(
        "lift coefficient at the stall (wind tunnel, paper text)"))] = 1.1569
    xf_c_zero_alpha: Annotated[float, Field(ge=0, le=1, description=(
        "centre of pressure / chord at alpha 0 (thin-airfoil theory: quarter chord)"))] = 0.25
    xf_c_broadside: Annotated[float, Field(ge=0, le=1, description=(
        "centre of pressure / chord at alpha 90 deg (plate normal to the flow: symmetry)"))] = 0.5
    sideslip0_gain: Annotated[float, Field(ge=0, le=1, description=(
        "g of f = 1 + g cos^2(alpha): cy and cx - cx0 at sideslip 0 over sideslip 90"))] = 0.05
    mach_pg_max: Annotated[float, Field(gt=0, lt=1, description=(
        "Mach number above which the Prandtl-Glauert factor is held"))] = 0.8
    cp_arm: Annotated[Literal["physical", "reversed"], Field(
        description="centre-of-pressure arm; reversed: mirrored behind the centre")] = "physical"
    damping: Annotated[Literal["strip", "none"], Field(
        description="damping moment of eq. (19)")] = "strip"
    damping_scale: Annotated[float, Field(gt=0, le=1e4, description="multiplies eq. (19)")] = 1.0

    TABLE_OPTIONS: ClassVar[tuple[str, ...]] = (
        "mach_scaling", "cx0", "alpha_stall_deg", "cy_max", "xf_c_zero_alpha", "xf_c_broadside",
        "sideslip0_gain", "mach_pg_max")

    def changed_table_options(self) -> list[str]:
        """The options of the constructed default table that differ from their defaults."""
        fields = type(self).model_fields
        return [k for k in self.TABLE_OPTIONS if getattr(self, k) != fields[k].default]

    QUASI_STEADY_OPTIONS: ClassVar[tuple[str, ...]] = ("rotational_lift_cr", "added_mass",
                                                        "stream_damping", "spin_friction")

    @model_validator(mode="before")
    @classmethod
    def _apply_preset(cls, data):
        if isinstance(data, dict) and data.get("preset") in cls.PRESETS:
            data = {**cls.PRESETS[data["preset"]], **data}
        return data

    @field_validator("table")
    @classmethod
    def _exists(cls, v):
        if v is not None and not os.path.isfile(v):
            raise ValueError(f"file not found: {v}")
        return v

    @model_validator(mode="after")
    def _options_of_default(self):
        if self.model == "paper":
            fields = type(self).model_fields
            given = [k for k in self.QUASI_STEADY_OPTIONS if getattr(self, k) != fields[k].default]
            if given:
                raise ValueError(f"{given[0]} applies to aero.model quasi_steady only")
        changed = self.changed_table_options()
        if self.table is not None and changed:
            raise ValueError(f"{changed[0]} applies to the constructed default table only; "
                             "a table file carries its own coefficients")
        return self


class Interference(_Strict):
    """Sec. 3.2: wake interference between chaffs (docs/model.md, "Interference")."""

    enabled: bool = True
    cutoff_radii: Annotated[float, Field(gt=1, le=100)] = 10.0  # eq. (40): 10 R
    distance_branch: Literal["smooth", "printed"] = "smooth"
    overlap_reference: Literal["full_disc", "half_disc"] = "full_disc"
    combine: Literal["strongest", "sum", "product"] = "strongest"
    min_factor: Annotated[float, Field(ge=-10, le=1)] = -0.178  # floor of "sum"
    # "product": a factor below this is 0, about f64's unit roundoff 2^-53 (docs/model.md)
    zero_below: Annotated[float, Field(ge=0, le=1e-3)] = 1.1e-16
    lift_ratio: Annotated[float, Field(ge=0, le=10)] = 1.0  # k of eq. (41)
    table_size: Annotated[int, Field(ge=1, le=2**30, strict=True)] | None = None  # default 2N, pow2
    every_steps: Annotated[int, Field(ge=1, le=1000, strict=True)] = 1  # factors refreshed every k steps
    # ... but every step before this time, while the stack separates (docs/model.md)
    every_step_until_s: Annotated[float, Field(ge=0, le=1e3)] = 0.05

    @field_validator("table_size")
    @classmethod
    def _pow2(cls, v):
        if v is not None and (v & (v - 1) or v < 64):
            raise ValueError("must be a power of two >= 64")
        return v


class Rotation(_Strict):
    model: Literal["scalar_j", "euler"] = "scalar_j"
    substeps: Annotated[int, Field(ge=1, le=1000, strict=True)] = 1


class Ground(_Strict):
    enabled: bool = True
    height_m: Annotated[float, Field(ge=-1e4, le=1e4)] = 0.0


class Time(_Strict):
    """docs/model.md, "Time stepping": with ``rtol`` each chaff sizes its own steps (up to
    ``dt_max_s``) for that tolerance, and ``dt_s`` is the time quantum of the outputs and
    the interference refreshes and the first trial step; ``rtol: null`` steps by ``dt_s``."""

    duration_s: Annotated[float, Field(gt=0, le=600)] = 2.0
    dt_s: Annotated[float, Field(gt=0, le=1e-2)] = 5.0e-5
    output_interval_s: Annotated[float, Field(gt=0, le=600)] = 0.05
    rtol: Annotated[float, Field(ge=1e-9, le=0.1)] | None = Field(1.0e-4, description=(
        "local error tolerance of each chaff's adaptive steps; null: fixed steps of dt_s"))
    dt_max_s: Annotated[float, Field(gt=0, le=0.1, description="largest adaptive step")] = 1.0e-3
    stop_when_grounded: bool = Field(True, description=(
        "stop at the first output time where the whole cloud is on the ground (extents.csv ends there)"))

    @field_validator("output_interval_s")
    @classmethod
    def _fit(cls, v, info):
        dt, duration = info.data.get("dt_s"), info.data.get("duration_s")
        if dt is not None and v < dt:
            raise ValueError("must be >= time.dt_s")
        if duration is not None:
            k = duration / v
            if k < 1 - 1e-9 or abs(k - round(k)) > 1e-6:
                raise ValueError(f"must divide time.duration_s ({duration}) a whole number of times")
        return v


class OutputSection(_Strict):
    snapshots: bool = True


class Numerics(_Strict):
    precision: Literal["f64", "f32"] = "f64"


class Scenario(_Strict):
    name: str = "scenario"
    description: str = ""
    seed: Annotated[int, Field(ge=0, le=2**63 - 1, strict=True)] = 1
    chaff: Chaff = Chaff()
    atmosphere: AtmosphereSection = AtmosphereSection()
    carrier: Carrier = Carrier(mach=0.7)
    launcher: Launcher = Launcher()
    packets: Packets = Packets()
    aero: Aero = Aero()
    interference: Interference = Interference()
    rotation: Rotation = Rotation()
    ground: Ground = Ground()
    time: Time = Time()
    output: OutputSection = OutputSection()
    numerics: Numerics = Numerics()
    cameras: list[Camera] = []
    burn: Burn = Burn()
    scene: Scene = Scene()
    uncertainty: Uncertainty = []  # inputs of `predict` (docs/prediction.md); last: checks the others

    def resolved(self) -> dict:
        """Plain dict with every default filled in (written as config.yaml)."""
        return self.model_dump(mode="json")
