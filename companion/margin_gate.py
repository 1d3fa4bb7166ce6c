"""Which gains the lateral law flies at the loop's delay, and whether it may fly at all.

From the loop delay (``companion.delay_estimate.DelayEstimate.margin_s``, once ``ready``) and the
controller file's delay tables (``companion.gain_bands``), each frame:

1. the pitch loop (the same for every lateral law) beyond its margin (``[margins.pitch]
   stable_s``): refused whatever ``on_margin`` says, as no lateral law can help it (the
   companion hands back, or does not engage);
2. the adaptive law's no-harm margin (``[margins.<law>] no_harm_s``) exceeded: ``[safety]
   on_margin = "refuse"`` refuses the law, ``"nominal"`` flies the nominal law (Eq 2.4) in
   its place;
3. the nominal law (flown, or fallen back to) beyond its own stable margin
   (``[margins.nominal] stable_s``): refused whatever ``on_margin`` says;
4. otherwise the gains of the band holding the delay (``[[delay_bands]]``; beyond the last band
   holding the law, that band's: the most cautious), else the file's ``[lateral.gains]``; the
   band flying is kept while the estimate stays within ``HYSTERESIS_S`` of it.

Until the first ready estimate, the prior (``[safety] delay_prior``): "band" (the default)
flies the gains of the last band holding the law (the most cautious) unless the law's no-harm
margin ends below that band's top (then, or with no band, as "nominal"); "nominal" flies the
nominal law, which does no harm at any delay by the no-harm criterion's definition, then the
law the estimate allows, started afresh (``FlightController.resume_law``); "file" flies the
file's gains. At the first ready estimate a band prior goes on in place if the estimate picks
its band, else the law starts afresh with the new gains (its states fit the prior's gains
only). Once an estimate has been ready, one not ready changes nothing.

Fallen back by a margin, a controller flies the nominal law until the next engagement (no
return to the adaptive law mid-flight). A change of decision is said once (one STATUSTEXT; a
refusal while engaged is said by the disengagement itself). A delay told in the file
(``[actuators] input_delay_s`` > 0) stands for the estimate's actuator part
(``companion.loop_delay.LoopDelay.in_force``): ready at once, no prior.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from .controller_config import ControllerConfig
from .core import FlightController
from .delay_estimate import DelayEstimate
from .gain_bands import PITCH, GainBand


@dataclass(frozen=True)
class Decision:
    """``kind``: "none" (no estimate, the file's gains), "prior" (the nominal law until the
    delay is measured), "shipped" (the file's gains), "band" (``band``'s gains; ``prior``: the
    prior's), "nominal" or "refuse"; equal decisions differ at most in the delay their text
    states."""

    kind: str
    band: GainBand | None = None
    text: str = field(default="", compare=False)
    prior: bool = False


NO_ESTIMATE = Decision("none")


def _last_band(config: ControllerConfig) -> GainBand | None:
    """The last band holding the file's law: its most cautious gains."""
    law = config.lateral.law
    return next((b for b in reversed(config.delay_design.bands) if law in b.gains), None)


def _measured(estimate: DelayEstimate | None) -> bool:
    """A delay the gate acts on: an estimate ready, with its margin delay known."""
    return estimate is not None and estimate.ready and estimate.margin_s is not None


def prior(config: ControllerConfig) -> Decision:
    """What flies until the delay is measured (``[safety] delay_prior``, module docstring)."""
    law, how = config.lateral.law, config.safety.delay_prior
    if law == "nominal" or how == "file":
        return NO_ESTIMATE
    unknown = "loop delay not measured yet"
    last = _last_band(config)
    margin = config.delay_design.margins.get(law)
    harmful_there = last is not None and margin is not None and margin.no_harm_s is not None \
        and margin.no_harm_s < last.max_delay_s
    if how == "band" and last is not None and not harmful_there:
        return Decision("band", last, f"{unknown}: {law} with the gains of the {last.text()} "
                                      "band until it is", prior=True)
    return Decision("prior", text=f"{unknown}: flying the nominal law until it is, then {law}")


def decide(config: ControllerConfig, estimate: DelayEstimate | None,
           longitudinal: bool = True) -> Decision:
    """The rules of the module docstring for the file's law at ``estimate`` (``longitudinal``:
    the pitch loop flies, and its margin counts)."""
    if not _measured(estimate):
        return prior(config)
    tau, law = estimate.margin_s, config.lateral.law
    tables = config.delay_design
    flying = law
    at = f"loop delay {1000 * tau:.0f} ms"
    pitch = tables.margins.get(PITCH)
    if longitudinal and pitch and pitch.stable_s is not None and tau > pitch.stable_s:
        return Decision("refuse", text=f"{at} beyond the pitch loop's stable margin "
                                       f"{1000 * pitch.stable_s:.0f} ms: refused")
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
    last = _last_band(config)
    if band is None and last is not None and tau >= last.max_delay_s:
        band = last  # beyond every band but within the margin: the most cautious gains
    if band is not None and law in band.gains:
        return Decision("band", band, f"{at}: {law} with the gains of the {band.text()} band")
    return Decision("shipped", text=f"{at}: {law} with the file's gains")


HYSTERESIS_S = 0.005
"""How far the estimate must leave the band flying before another band's (or the file's) gains
are taken."""


_UNDECIDED = object()


class MarginGate:
    """Applies ``decide`` to the controller flying, once per change (module docstring);
    decides only when the delay it decides on changes."""

    def __init__(self, config: ControllerConfig, longitudinal: bool = True) -> None:
        self.config = config
        self.longitudinal = longitudinal
        self.decision = NO_ESTIMATE
        self._measured = False  # an estimate has been ready: the prior is over
        # the controller last applied to and its decision; the one fallen back to nominal (the
        # objects, not their ids: a new controller may take a freed one's id)
        self._applied: tuple[FlightController, Decision] | None = None
        self._fallen: FlightController | None = None
        self._decided: tuple[object, Decision] = (_UNDECIDED, NO_ESTIMATE)  # (delay, decide's)

    def update(self, estimate: DelayEstimate | None, controller: FlightController | None,
               engaged: bool, say: Callable[[str], None]) -> str | None:
        """Decide, retune or fall back ``controller`` if the decision or the controller is
        new; the reason to refuse the law, if any."""
        ready = _measured(estimate)
        delay = estimate.margin_s if ready else None  # all ``decide`` depends on
        if delay != self._decided[0]:
            self._decided = delay, decide(self.config, estimate, self.longitudinal)
        decision = self._decided[1]
        held = self.decision
        if self._measured and not ready:
            decision = held  # the prior is for the start only
        elif held.kind == "band" and not held.prior and decision.kind in ("band", "shipped") \
                and held.band.min_delay_s - HYSTERESIS_S <= estimate.margin_s \
                < held.band.max_delay_s + HYSTERESIS_S:
            decision = held  # an estimate wandering about a band's edge changes nothing
        self._measured = self._measured or ready
        if decision != self.decision:
            self.decision = decision
            if decision.text and not (decision.kind == "refuse" and engaged):
                say(decision.text)
        if controller is not None and not (self._applied and self._applied[0] is controller
                                           and self._applied[1] == decision):
            self._apply(controller, decision)
            self._applied = (controller, decision)
        return decision.text if decision.kind == "refuse" else None

    def _apply(self, controller: FlightController, decision: Decision) -> None:
        law = self.config.lateral.law
        if controller is self._fallen or decision.kind == "refuse":
            return  # nominal until the next engagement; refused: the supervisor hands back
        if decision.kind in ("prior", "nominal"):
            controller.fall_back_to_nominal()
            self._fallen = controller if decision.kind == "nominal" else None
            return
        before = self._applied[1] if self._applied and self._applied[0] is controller else None
        if before is not None and before.prior and decision.band != before.band:
            # the band prior's states hold for its own gains only: the law starts afresh with
            # the new ones, the prior's adaptive contribution faded out (bumpless)
            controller.fall_back_to_nominal()
        controller.resume_law()  # after a prior (nothing otherwise)
        if decision.kind == "band" and decision.band is not None:
            controller.retune(decision.band.gains[law])
        elif before is not None and before.kind == "band":
            controller.retune(self.config.lateral.gains.of(law))
