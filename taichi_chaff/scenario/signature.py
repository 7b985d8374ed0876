"""The carrier's infrared signature in the rendered frames (``carrier.signature``): a hot
body and an exhaust plume moving with the carrier. Values and their sources, or
"assumed": docs/rendering.md, "The carrier".
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from taichi_chaff.scenario.base import Strict

Length = Annotated[float, Field(gt=0, le=200)]
Emissivity = Annotated[float, Field(ge=0, le=1)]
Temperature = Annotated[float, Field(gt=0, le=5000)]

# A rocket sled (the sled test's carrier) and a fighter-sized aircraft with its engine's
# plume; docs/rendering.md, "The carrier".
SIGNATURE_PRESETS = {
    "sled": dict(body_length_m=4.0, body_diameter_m=0.6, body_emissivity=0.9, plume_length_m=6.0,
                 plume_diameter_m=0.4, plume_spread=3.0, plume_temperature_k=1800.0,
                 plume_decay_m=2.0, plume_emissivity=0.5),
    "aircraft": dict(body_length_m=15.0, body_diameter_m=1.5, body_emissivity=0.8, plume_length_m=12.0,
                     plume_diameter_m=1.0, plume_spread=2.0, plume_temperature_k=800.0,
                     plume_decay_m=4.0, plume_emissivity=0.3),
}


class CarrierSignature(Strict):
    """The carrier's body (a side-on cylinder at the recovery temperature of its flight, or
    a given one) and its exhaust plume (a cone behind it whose gas cools exponentially to
    the air temperature), centred on the launcher's position at launch and moving with the
    carrier's speed along its direction."""

    enabled: bool = False
    preset: Literal["sled", "aircraft"] = Field("sled", description=(
        "named carrier: sets the sizes, temperatures and emissivities not given"))
    body_length_m: Length = 4.0
    body_diameter_m: Length = 0.6
    body_temperature_k: Temperature | Literal["recovery"] = "recovery"
    body_emissivity: Emissivity = 0.9
    plume_length_m: Annotated[float, Field(ge=0, le=500)] = 6.0  # 0: no plume
    plume_diameter_m: Length = 0.4  # at the nozzle
    plume_spread: Annotated[float, Field(ge=1, le=20)] = 3.0  # diameter at the end / at the nozzle
    plume_temperature_k: Temperature = 1800.0  # gas at the nozzle
    plume_decay_m: Length = 2.0  # e-folding length of the gas's excess temperature
    plume_emissivity: Emissivity = 0.5  # in-band, of the plume's thickness
    plume_segments: Annotated[int, Field(ge=1, le=64)] = 8  # quads drawn along the plume

    @model_validator(mode="before")
    @classmethod
    def _preset(cls, data):
        """The preset's values under the keys given (an unknown name fails on ``preset``)."""
        if isinstance(data, dict):
            return {**SIGNATURE_PRESETS.get(data.get("preset", "sled"), {}), **data}
        return data
