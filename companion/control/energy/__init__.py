"""The adaptive energy-based longitudinal controller of chapter 6 and a fixed-gain TECS."""

from .energy import outer_adaptation_figures, outer_gains_for
from .fixed_tecs import FixedGainTECS, design_fixed_tecs
from .longitudinal import AdaptiveEnergyController, LongitudinalInputs, LongitudinalOutputs
from .params import (
    AirframeModel,
    ControllerParams,
    ControllerSwitches,
    EnergyParams,
    FlightPathParams,
    Limits,
    PitchSASParams,
)

__all__ = [
    "AdaptiveEnergyController", "LongitudinalInputs", "LongitudinalOutputs", "AirframeModel",
    "ControllerParams", "ControllerSwitches", "EnergyParams", "FlightPathParams", "Limits",
    "PitchSASParams", "FixedGainTECS", "design_fixed_tecs", "outer_adaptation_figures",
    "outer_gains_for",
]
