"""Which gains the lateral law flies at the loop's delay, and whether it may fly at all.

From the total delay (``companion.delay_estimate.DelayEstimate``, once ``ready``) and the
controller file's delay tables (``companion.gain_bands``), each frame:

1. the adaptive law's no-harm margin (``[margins.<law>] no_harm_s``) exceeded: ``[safety]
   on_margin = "refuse"`` refuses the law (the companion hands back, or does not engage),
   ``"nominal"`` flies the nominal law (Eq 2.4) in its place;
2. the nominal law (flown, or fallen back to) beyond its own stable margin
   (``[margins.nominal] stable_s``): refused whatever ``on_margin`` says;
3. otherwise the gains of the band holding the delay (``[[delay_bands]]``; beyond the last band
   holding the law, that band's: the most cautious), else the file's ``[lateral.gains]``; the
   band flying is kept while the estimate stays within ``HYSTERESIS_S`` of it.

Fallen back, a controller flies the nominal law until the next engagement (no return to the
adaptive law mid-flight). A change of decision is said once (one STATUSTEXT; a refusal while
engaged is said by the disengagement itself). With no estimate, or one not ready, nothing
changes: the file's gains fly. A delay told in the file (``[actuators] input_delay_s`` > 0)
stands for the estimate's actuator part (``companion.loop_delay.LoopDelay.in_force``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from .controller_config import ControllerConfig
from .core import FlightController
from .delay_estimate import DelayEstimate
from .gain_bands import GainBand


@dataclass(frozen=True)
class Decision:
    """``kind``: "none" (no estimate), "shipped" (the file's gains), "band", "nominal" or
    "refuse"; equal decisions
    differ at most in the delay their text states."""

    kind: str
    band: GainBand | None = None
    text: str = field(default="", compare=False)


NO_ESTIMATE = Decision("none")


def decide(config: ControllerConfig, estimate: DelayEstimate | None) -> Decision:
    """The rules of the module docstring for the file's law at ``estimate``."""
    if estimate is None or not estimate.ready or estimate.total_s is None:
        return NO_ESTIMATE
    tau, law = estimate.total_s, config.lateral.law
    tables = config.delay_design
    flying = law
    at = f"loop delay {1000 * tau:.0f} ms"
    margin = tables.margins.get(law)
    if law != "nominal" and margin and margin.no_harm_s is not None and tau > margin.no_harm_s:
        beyond = f"{at} beyond {law}'s no-harm margin {1000 * margin.no_harm_s:.0f} ms"
        if config.safety.on_margin == "refuse":
            return Decision("refuse", text=f"{beyond}: {law} refused")
        flying = "nominal"
        fallback = Decision("nominal", text=f"{beyond}: flying the nominal law")
    nominal = tables.margins.get("nominal")
    if flying == "nominal" and nominal and nominal.stable_s is not None \
            and tau > nominal.stable_s:
        return Decision("refuse", text=f"{at} beyond the nominal law's stable margin "
                                       f"{1000 * nominal.stable_s:.0f} ms: refused")
    if flying != law:
        return fallback
    band = tables.band_for(tau)
    last = next((b for b in reversed(tables.bands) if law in b.gains), None)
    if band is None and last is not None and tau >= last.max_delay_s:
        band = last  # beyond every band but within the margin: the most cautious gains
    if band is not None and law in band.gains:
        return Decision("band", band, f"{at}: {law} with the gains of the {band.text()} band")
    return Decision("shipped", text=f"{at}: {law} with the file's gains")


HYSTERESIS_S = 0.005
"""How far the estimate must leave the band flying before another band's (or the file's) gains
are taken."""


class MarginGate:
    """Applies ``decide`` to the controller flying, once per change (module docstring)."""

    def __init__(self, config: ControllerConfig) -> None:
        self.config = config
        self.decision = NO_ESTIMATE
        self._applied: tuple[int, Decision] | None = None  # (id of the controller, decision)
        self._fallen: int | None = None  # id of the controller fallen back to nominal

    def update(self, estimate: DelayEstimate | None, controller: FlightController | None,
               engaged: bool, say: Callable[[str], None]) -> str | None:
        """Decide, retune or fall back ``controller`` if the decision or the controller is
        new; the reason to refuse the law, if any."""
        decision = decide(self.config, estimate)
        held = self.decision
        if held.kind == "band" and decision.kind in ("band", "shipped") \
                and held.band.min_delay_s - HYSTERESIS_S <= estimate.total_s \
                < held.band.max_delay_s + HYSTERESIS_S:
            decision = held  # an estimate wandering about a band's edge changes nothing
        if decision != self.decision:
            self.decision = decision
            if decision.text and not (decision.kind == "refuse" and engaged):
                say(decision.text)
        if controller is not None and self._applied != (id(controller), decision):
            self._apply(controller, decision)
            self._applied = (id(controller), decision)
        return decision.text if decision.kind == "refuse" else None

    def _apply(self, controller: FlightController, decision: Decision) -> None:
        law = self.config.lateral.law
        if id(controller) == self._fallen:  # nominal until the next engagement
            return
        if decision.kind == "nominal":
            controller.fall_back_to_nominal()
            self._fallen = id(controller)
        elif decision.kind == "band" and decision.band is not None:
            controller.retune(decision.band.gains[law])
        elif self._applied is not None and self._applied[0] == id(controller) \
                and self._applied[1].kind == "band":
            controller.retune(self.config.lateral.gains.of(law))
