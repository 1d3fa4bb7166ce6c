"""``mission design --controller FILE --delay-band LO,HI [--delay-s D ...]``: delay-aware
adaptation gains per band of loop delay, checked by flights, written as the controller
file's ``[[delay_bands]]`` (``companion.gain_bands``; the companion picks the band of its
measured or told delay, ``companion.margin_gate``).

The rule (each of ``BAND_LAWS``): hold the phase the delay costs at the adaptive loop's own
frequencies, omega tau, at the value the file's gains tolerate at tau_0, the largest delay
where they do no harm (the law's ``[margins] no_harm_s``, or ``--ref-delay-s``). Two
frequencies set the adaptive loop:

- the gradient loop's. With the regressor frozen at phi, xi = W~^T phi obeys
  xi' = -Gamma ||phi||^2 B^T P e while e' = A_r e + B xi(t - tau): a second-order loop whose
  natural frequency (scalar case) is omega_a = sqrt(Gamma ||phi||^2 B^T P B), so
  omega_a tau = const gives Gamma(tau) = Gamma_0 (tau_0 / tau)^2;
- the filters' (Eq 2.12, CMRAC and IR-MRAC): Delta_f, phi_f and with them the information
  terms of Eq 3.4 respond up to the corner omega_f, so omega_f tau = const gives
  omega_f(tau) = omega_f0 tau_0 / tau.

Below tau_0 the file's gains stay; a band takes its upper end, tau = HI. The other gamma
terms stay as the file has them (they act through Gamma: Eq 3.4's L(t) <= Gamma).
Measured (c172p, default flight in process, delay told, bank RMS before the fault, deg; the
nominal law 0.19 at 50 ms, 0.27 at 90 ms): Gamma alone is not monotone in its effect (50 ms,
Gamma 10 / 5 / 3 / 2: 2.05 / 2.72 / 3.06 / 0.15) and does not suffice at 90 ms (Gamma 0.28:
0.75), where the corner does (Gamma 0.3 with omega_f 3 rad/s: 0.21); scaling gamma_1 and
gamma_2 with Gamma made things worse (70 ms, Gamma 2: 1.15 -> 1.68), and so did a larger
gamma_m or gamma_1. Hence the check.

The check (``check_band``): the check scenario (the default flight unless ``--scenario``) at
every actuator delay the plant can fly in the band, each whole plant step (JSBSim's 1/120 s)
from LO to HI (SIM_ACT_DELAY rounds to them), with that delay told (``input_delay_s``), the
nominal law and the law with the band's gains, flown in process (``mission.inprocess``: the
design's flight, no link; ``--workers`` processes). The law must do no harm at each
(``mission.margin_no_harm.no_harm``: bank RMS before the fault <= 1.1x the nominal law's,
after <= 1.0x). Why every step and not the two ends: the harm is not monotone in the delay
(measured, c172p, the 0.09..0.13 s band's IR-MRAC gains that passed the two-end check, Gamma
0.53: bank RMS before / after 0.228 / 0.719 at 108 ms, 1.289 after at 117 ms and 1.364 at
125 ms against the nominal law's 1.036 and 1.067). A band that fails has its scale halved and
is flown again, at most ``HALVINGS`` times; one that never passes is left out (the
margin gate then decides there). Why not over MAVLink: on the pipe, today's sample gate
(``companion.gate``, ATTITUDE q against its prediction) hands back even the nominal law at
40 and 60 ms of actuator delay (measured: nominal disengaged in both flights of the default
scenario), so a pipe check would judge the gate, not the gains.
"""

from __future__ import annotations

import json
import math
import sys
from dataclasses import fields, replace
from pathlib import Path

from companion.config import ConfigError
from companion.controller_config import ControllerConfig, load_controller, save_controller
from companion.gain_bands import BAND_LAWS, GainBand
from companion.input_delay import MAX_DELAY_S

from .margin_no_harm import no_harm

HALVINGS = 3
CORNER = {"mrac": False, "cmrac": True, "ir_mrac": True}
"""Whether the law has the filters of Eq 2.12 (its omega_f follows the rule)."""


def rule_scale(tau_s: float, ref_s: float) -> float:
    """min(1, tau_0 / tau) of the module docstring: omega_f's factor (Gamma's squared)."""
    return 1.0 if tau_s <= ref_s else ref_s / tau_s


def scaled_gains(config: ControllerConfig, law: str, corner: float, gamma: float):
    """The file's gains of ``law`` with omega_f times ``corner`` (if it has filters) and Gamma
    times ``gamma``."""
    g = config.lateral.gains.of(law)
    extra = {"omega_f": g.omega_f * corner} if CORNER[law] else {}
    return replace(g, Gamma=g.Gamma * gamma, **extra)


def delayed_scenario(scenario: Path, delay_s: float, out: Path) -> Path:
    """``scenario`` with SIM_ACT_DELAY = ``delay_s`` from t = 0."""
    import tomllib

    from companion.dataclass_toml import dumps
    from mission.scenario import load_scenario

    doc = tomllib.loads(scenario.read_text())
    doc["controller"]["file"] = str(load_scenario(scenario).controller_file.resolve())
    doc["fault"] = [{"t_s": 0.0, "name": "SIM_ACT_DELAY", "value": delay_s},
                    *doc.get("fault", [])]
    path = out / f"check_{delay_s:g}.toml"
    path.write_text(dumps(doc))
    return path


def check_flight(scenario: Path, config: ControllerConfig) -> dict[str, str]:
    """One in-process flight (``mission.inprocess``), as a cases.csv-like row."""
    from companion.control.validation import NonFiniteError

    from .inprocess import fly

    try:
        m = fly(scenario, law=config.lateral.law, config=config).metrics
    except (NonFiniteError, ValueError, RuntimeError) as exc:
        return {"status": f"error: {exc}"}
    return {"status": "ok", "disengagements": "0", "engaged_fraction": "1.0",
            **{k: f"{m[k]:.6g}" for k in ("bank_rms_before_deg", "bank_rms_after_deg")}}


def check_delays(band: GainBand) -> list[float]:
    """The actuator delays the plant flies in ``band``: each whole plant step from its lower
    to its upper end (``JsbsimAircraft`` rounds SIM_ACT_DELAY to its integration step)."""
    import inspect

    from plant_bridge.jsbsim_aircraft import JsbsimAircraft

    dt = inspect.signature(JsbsimAircraft).parameters["dt_s"].default
    return [k * dt for k in range(round(band.min_delay_s / dt), round(band.max_delay_s / dt) + 1)]


def check_band(config: ControllerConfig, law: str, band: GainBand, scenario: Path, out: Path,
               workers: int) -> tuple[bool, dict[str, dict[str, str]]]:
    """Fly the check of the module docstring for ``band``; (passed, {"<delay ms>." + law or
    "nominal": row})."""
    from concurrent.futures import ProcessPoolExecutor

    out.mkdir(parents=True, exist_ok=True)
    flights = {}
    delays = {f"{1000 * d:.1f}": d for d in check_delays(band)}
    for at, d in delays.items():
        told = replace(config, actuators=replace(config.actuators, input_delay_s=d))
        path = delayed_scenario(scenario, d, out)
        lateral = replace(told.lateral, gains=replace(told.lateral.gains, **band.gains))
        flights[f"{at}.nominal"] = (path, told.with_law("nominal"))
        flights[f"{at}.{law}"] = (path, replace(told, lateral=lateral).with_law(law))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {k: pool.submit(check_flight, *v) for k, v in flights.items()}
        rows = {k: f.result() for k, f in futures.items()}
    (out / "check.json").write_text(json.dumps(rows, indent=2) + "\n")
    return all(no_harm(rows[f"{at}.{law}"], rows[f"{at}.nominal"]) for at in delays), rows


def design_bands(config: ControllerConfig, bands: list[tuple[float, float]], laws: list[str],
                 out: Path, *, scenario: Path, ref_delay_s: float | None = None,
                 workers: int = 1, check: bool = True, echo: bool = True
                 ) -> tuple[ControllerConfig, list[str]]:
    """The file with ``[[delay_bands]]`` for ``bands`` (module docstring), and a line per
    band and law saying what was chosen and how it flew (the bands merged by
    ``merged_bands``)."""
    bad = [law for law in laws if law not in BAND_LAWS]
    if bad or not laws:
        raise ConfigError("--law", "law", "one of " + ", ".join(BAND_LAWS), ",".join(bad))
    spans = sorted(bands)
    for (lo, hi), nxt in zip(spans, spans[1:] + [(math.inf, math.inf)], strict=True):
        if not 0.0 <= lo < hi <= MAX_DELAY_S or hi > nxt[0]:
            raise ConfigError("--delay-band", "delay band", f"0 <= LO < HI <= {MAX_DELAY_S:g} s, "
                              "bands not overlapping", [lo, hi])
    report: list[str] = []
    chosen: dict[tuple[float, float], dict] = {span: {} for span in spans}
    for law in laws:
        margin = config.delay_design.margins.get(law)
        ref = ref_delay_s if ref_delay_s is not None else (margin.no_harm_s if margin else None)
        if ref is None or not ref > 0:
            raise ConfigError("--ref-delay-s", "ref_delay_s", f"a positive delay (no "
                              f"[margins.{law}] no_harm_s in the file)", ref)
        for lo, hi in spans:
            corner = rule_scale(hi, ref)
            scale = corner ** 2
            for attempt in range(HALVINGS + 1):
                gains = scaled_gains(config, law, corner, scale)
                band = GainBand(lo, hi, {law: gains})
                if not check:
                    passed, rows = True, {}
                    break
                passed, rows = check_band(config, law, band, scenario,
                                          out / f"{law}-{lo:g}-{hi:g}-{attempt}", workers)
                if passed:
                    break
                scale /= 2.0
            text = ", ".join(f"{f.name} {getattr(gains, f.name):.4g}" for f in fields(gains)
                             if f.name in ("Gamma", "omega_f"))
            flown = "; ".join(f"{k} {r.get('bank_rms_before_deg')}/{r.get('bank_rms_after_deg')}"
                              for k, r in rows.items())
            verdict = "unchecked" if not check else ("no harm" if passed else "harm: left out")
            report.append(f"{law} {lo:g}..{hi:g} s: {text} ({verdict}"
                          + (f"; {flown})" if flown else ")"))
            if echo:
                print(report[-1], file=sys.stderr)
            if passed:
                chosen[(lo, hi)][law] = gains
    design = replace(config.delay_design,
                     bands=merged_bands(config.delay_design.bands, chosen, laws))
    return replace(config, delay_design=design), report


def merged_bands(old: tuple[GainBand, ...], chosen: dict[tuple[float, float], dict],
                 laws: list[str]) -> tuple[GainBand, ...]:
    """The file's bands ``old`` with ``chosen`` ({span: {law: gains}}, the spans designed for
    ``laws``, a law only where it passed): a band of the file with the same span keeps the
    gains of the laws not designed, and loses those of a designed law that failed there; one
    overlapping a designed span otherwise is replaced."""
    same = {(b.min_delay_s, b.max_delay_s): b.gains for b in old}
    new = []
    for (lo, hi), gains in sorted(chosen.items()):
        kept = {law: g for law, g in same.get((lo, hi), {}).items() if law not in laws}
        if kept or gains:
            new.append(GainBand(lo, hi, {**kept, **gains}))
    others = [b for b in old  # replaced where the new bands lie
              if not any(b.min_delay_s < hi and lo < b.max_delay_s for lo, hi in chosen)]
    return tuple(sorted(others + new, key=lambda b: b.min_delay_s))


def file_header(controller: Path) -> str:
    """The comment lines on top of a controller file (to write them back)."""
    return "\n".join(line[2:] for line in controller.read_text().splitlines()
                     if line.startswith("# "))


def parse_band(text: str) -> tuple[float, float]:
    """``LO,HI`` in seconds."""
    try:
        lo, hi = (float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError("--delay-band", "delay band", "LO,HI in seconds", text) from None
    return lo, hi


def delay_band_of(delay_s: float) -> tuple[float, float]:
    """``--delay-s D``: the band [0.8 D, 1.25 D) around it."""
    return round(0.8 * delay_s, 6), round(min(1.25 * delay_s, MAX_DELAY_S), 6)


def run_delay_design(args) -> int:
    """``mission design --controller FILE --delay-band ...`` (``mission.design``'s parser)."""
    from .commands import run_command
    from .scenario import DEFAULT_SCENARIO

    def go() -> int:
        if not args.controller or not (args.delay_band or args.delay_s):
            raise ConfigError("--controller", "controller", "a controller file with "
                              "--delay-band or --delay-s")
        config = load_controller(args.controller)
        bands = [parse_band(b) for b in args.delay_band or []]
        bands += [delay_band_of(d) for d in args.delay_s or []]
        out = Path(args.check_dir or Path("runs") / "design_delay")
        new, _ = design_bands(config, bands, args.band_law or ["ir_mrac"], out,
                              scenario=Path(args.scenario or DEFAULT_SCENARIO),
                              ref_delay_s=args.ref_delay_s, workers=args.workers,
                              check=not args.no_check)
        target = Path(args.out or args.controller)
        save_controller(new, target, file_header(Path(args.controller)))
        print(f"mission design: wrote {len(new.delay_design.bands)} delay bands to {target}")
        return 0

    return run_command("design", go, (ConfigError,))
