"""A JSBSim aircraft behind the :class:`~plant_bridge.aircraft.AircraftPlant` interface.

Any JSBSim model by name (the pip package's ``aircraft/``: c172p, c172x, F4N, J3Cub, ...) or by
path to an aircraft folder or XML file. The model is loaded from an instrumented copy written in
a temporary directory (``plant_bridge.faults.write_instrumented_copy``: fault hooks added, the
model's ``<output>`` directives removed) and trimmed in straight and level flight.

Sign conventions, found by experiment on c172p, J3Cub and F4N (a +0.2 step of each JSBSim
command from trim, rate after 0.25 s; ``tests/plant_bridge/test_jsbsim_aircraft.py`` checks the
mapped result):

==========  ============================  =================  ============================
surface     JSBSim ``fcs/*-cmd-norm`` +   aircraft.py +      mapping
==========  ============================  =================  ============================
aileron     rolls right (p > 0)           rolls right        jsbsim = +aileron
elevator    pitches nose down (q < 0)     pitches nose up    jsbsim = -elevator
rudder      yaws nose left (r < 0)        yaws nose right    jsbsim = -rudder
throttle    0..1 more thrust              0..1               jsbsim = throttle (all engines)
==========  ============================  =================  ============================

The ``fcs/*-pos-norm`` outputs carry the sign of their command. JSBSim's trim writes elevator trim
into ``fcs/pitch-trim-cmd-norm`` and aileron, rudder and throttle trim into their
``*-cmd-norm``; the FCS of these models sums ``*-cmd-norm`` and ``*-trim-cmd-norm``. The plant
keeps the three ``*-trim-cmd-norm`` at their trimmed values and writes
``*-cmd-norm = jsbsim_absolute - trim_cmd``, so ``trim`` (absolute, aircraft.py signs) reproduces
the trimmed JSBSim inputs exactly and any command goes on top of JSBSim's trim.

Airspeed: ``airspeed_mps`` and ``AircraftState.airspeed_mps`` are *calibrated* airspeed
(JSBSim ``vc``), which is what ArduPilot's VFR_HUD airspeed reports;
``plant_bridge.airdata.calibrated_from_true`` converts a true airspeed (e.g. the thesis's F-4
case, 186 m/s TAS at 24000 ft).

Start: airborne, trimmed in straight and level flight at ``altitude_m`` (MSL) over ground at
``ground_elevation_m``; or ``on_ground``: at rest on its gear at the ground (JSBSim's ground
trim), engine running, every command zero.

Per integration step the plant applies, in order: the actuator transport delay (a FIFO of past
commands at the integration rate), the surface rate limit, the mapping above, the wheel brakes
(full at zero throttle, as a pilot holding them at idle; released by any throttle),
``FGFDMExec.run``.
"""

from __future__ import annotations

import math
import operator
import tempfile
from collections import deque
from pathlib import Path

import jsbsim
import numpy as np

from plant_bridge.aircraft import AircraftState, Controls, FaultSpec
from plant_bridge.faults import FAULTS, InstrumentedModel, write_instrumented_copy
from plant_bridge.jsbsim_faults import FT, JsbsimFaults
from plant_bridge.jsbsim_loading import captured_jsbsim_log, resolve_aircraft
from plant_bridge.jsbsim_readings import HEALTH, READ, SensorNoise, measured_state, true_state
from plant_bridge.jsbsim_trim import TrimError, linearize, rest_on_ground, trim_level

__all__ = ["JsbsimAircraft", "TrimError"]

_MAX_DELAY_S = FAULTS["SIM_ACT_DELAY"].maximum

_HEALTH_OF = operator.itemgetter(*(READ.index(p) for p in HEALTH))
"""The ``HEALTH`` values of a ``READ`` list."""

_MAX_CONTACTS = 32
"""Structure contact points (``contact/unit[i]``) looked for besides the gear."""


class JsbsimAircraft:
    """A trimmed JSBSim aircraft with the fault set of :mod:`plant_bridge.faults`.

    ``airspeed_mps`` is calibrated airspeed; ``altitude_m`` above mean sea level; ``heading_deg``
    true. ``dt_s`` is the integration step; ``seed`` seeds the sensor noise (numpy) and JSBSim's
    turbulence (``atmosphere/randomseed``). Raises ``ValueError`` for a bad aircraft or argument
    and :class:`TrimError` when straight and level trim fails.
    """

    def __init__(
        self,
        aircraft: str = "c172p",
        *,
        airspeed_mps: float = 50.0,
        altitude_m: float = 1000.0,
        heading_deg: float = 0.0,
        lat_deg: float = -35.363261,
        lon_deg: float = 149.165230,
        ground_elevation_m: float = 0.0,
        on_ground: bool = False,
        dt_s: float = 1 / 120,
        seed: int = 0,
    ) -> None:
        for label, value in (("airspeed_mps", airspeed_mps), ("altitude_m", altitude_m),
                             ("heading_deg", heading_deg), ("lat_deg", lat_deg),
                             ("lon_deg", lon_deg), ("ground_elevation_m", ground_elevation_m),
                             ("dt_s", dt_s)):
            if not math.isfinite(value):
                raise ValueError(f"{label}: expected a finite number, got {value}")
        if airspeed_mps <= 0 or dt_s <= 0 or dt_s > 0.1:
            raise ValueError(f"airspeed_mps must be > 0 and dt_s in (0, 0.1], got "
                             f"{airspeed_mps} and {dt_s}")
        if not on_ground and altitude_m <= ground_elevation_m:
            raise ValueError(f"an airborne start at {altitude_m:g} m MSL is not above the ground "
                             f"at {ground_elevation_m:g} m")
        aircraft = str(aircraft)
        self.aircraft = aircraft
        self.dt_s = float(dt_s)
        self.seed = int(seed)
        self._condition = (f"{aircraft} at {airspeed_mps:g} m/s calibrated, {altitude_m:g} m, "
                           f"heading {heading_deg:g} deg")
        name, source, engine, systems = resolve_aircraft(aircraft)
        self.model_name = name

        jsbsim.FGJSBBase().debug_lvl = 0  # silence the banner before FGFDMExec is built
        with (tempfile.TemporaryDirectory(prefix="jsbsim-plant-") as scratch,
              captured_jsbsim_log() as log):
            self.model: InstrumentedModel = write_instrumented_copy(source, Path(scratch), name)
            fdm = jsbsim.FGFDMExec(jsbsim.get_default_root_dir())
            fdm.set_debug_level(0)
            fdm.set_output_path(scratch)
            try:
                loaded = fdm.load_model_with_paths(name, scratch, str(engine), str(systems))
            except jsbsim.BaseError as error:
                raise ValueError(f"JSBSim could not load aircraft {aircraft!r}: {error} "
                                 f"{log.text()}") from None
            if not loaded:
                raise ValueError(f"JSBSim could not load aircraft {aircraft!r} ({source}): "
                                 f"{log.text()}")
        self._fdm = fdm
        self._pm = fdm.get_property_manager()
        fdm.set_dt(self.dt_s)
        fdm["atmosphere/randomseed"] = self.seed
        fdm["simulation/randomseed"] = self.seed
        self._n_engines = fdm.get_propulsion().get_num_engines()

        self._trim_offsets = (0.0, 0.0, 0.0)
        fdm["ic/lat-geod-deg"] = lat_deg
        fdm["ic/long-gc-deg"] = lon_deg
        fdm["ic/terrain-elevation-ft"] = ground_elevation_m / FT
        fdm["ic/psi-true-deg"] = heading_deg
        if on_ground:
            self._condition = f"{aircraft} on the ground at {ground_elevation_m:g} m"
            self.trim = rest_on_ground(fdm, self._condition)
        else:
            self.trim, self._trim_offsets = trim_level(fdm, self._pm, self._condition,
                                                       airspeed_mps, altitude_m)
        self._brake_nodes = [self._pm.get_node(f"fcs/{side}-brake-cmd-norm")
                             for side in ("left", "right")
                             if self._pm.hasNode(f"fcs/{side}-brake-cmd-norm")]
        self._brake = 0.0
        self._wow_nodes = [self._pm.get_node(path) for path in (
            ["gear/wow"] + [f"contact/unit[{i}]/WOW" for i in range(_MAX_CONTACTS)])
            if self._pm.hasNode(path)]

        self._fault_set = JsbsimFaults(fdm, self.model, aircraft, self._write)
        self._faults = self._fault_set.values
        self._cg_ref_in = self._fault_set.cg_ref_in

        self._set_commands = tuple(self._node(f"fcs/{s}-cmd-norm").set_double_value
                                   for s in ("aileron", "elevator", "rudder"))
        self._set_throttles = tuple(self._node(f"fcs/throttle-cmd-norm[{i}]").set_double_value
                                    for i in range(self._n_engines))
        nodes = [self._first_node(names) for names in (
            ("fcs/left-aileron-pos-norm", "fcs/aileron-pos-norm"),
            ("fcs/elevator-pos-norm",), ("fcs/rudder-pos-norm",), ("fcs/throttle-pos-norm",))]
        self._surface_reads = tuple(  # (index, sign, getter or None: the actuator instead)
            (i, sign, None if node is None else node.get_double_value)
            for i, (sign, node) in enumerate(zip((1.0, -1.0, -1.0, 1.0), nodes, strict=True)))

        trim_vector = (self.trim.aileron, self.trim.elevator, self.trim.rudder,
                       self.trim.throttle)
        self._command: tuple[float, float, float, float] = trim_vector
        self._actuator = list(trim_vector)
        self._history: deque[tuple[float, float, float, float]] = deque(
            [trim_vector] * (math.ceil(_MAX_DELAY_S / self.dt_s) + 1),
            maxlen=math.ceil(_MAX_DELAY_S / self.dt_s) + 1)
        self._truth_cache: tuple[int, dict[str, float]] | None = None
        self._delay_steps = 0
        self._steps = 0
        self._getters_read = tuple(self._node(p).get_double_value for p in READ)
        self._read_step = -1
        self._values: list[float] = []
        self._surfaces_read = self.trim
        self._noise = SensorNoise(self.seed)

    # --- set-up -------------------------------------------------------------------------------

    def _node(self, path: str) -> jsbsim.FGPropertyNode:
        node = self._pm.get_node(path)
        if node is None:
            raise ValueError(f"aircraft {self.aircraft!r} has no JSBSim property {path}")
        return node

    def _read(self) -> list[float]:
        """The values of ``jsbsim_readings.READ`` now, and the surfaces (``_surfaces_read``):
        read once per integration step and fault setting."""
        if self._read_step != self._steps:
            self._values = [get() for get in self._getters_read]
            self._surfaces_read = self._surfaces()
            self._read_step = self._steps
        return self._values

    def _write(self, path: str, value: float) -> None:
        """Set an existing JSBSim property (never create one: a typo here must raise)."""
        self._node(path).set_double_value(value)

    def _first_node(self, paths: tuple[str, ...]) -> jsbsim.FGPropertyNode | None:
        for path in paths:
            if self._pm.hasNode(path):
                return self._pm.get_node(path)
        return None

    # --- AircraftPlant ------------------------------------------------------------------------

    def set_controls(self, controls: Controls) -> None:
        """Command absolute surfaces (aircraft.py signs, clipped to [-1, 1]) and throttle [0, 1]."""
        values = (controls.aileron, controls.elevator, controls.rudder, controls.throttle)
        if not all(map(math.isfinite, values)):
            raise ValueError(f"non-finite control command {controls}")
        self._command = (min(max(values[0], -1.0), 1.0), min(max(values[1], -1.0), 1.0),
                         min(max(values[2], -1.0), 1.0), min(max(values[3], 0.0), 1.0))

    def step(self, n: int = 1) -> None:
        """Advance ``n`` integration steps (delay, rate limit, mapping, JSBSim run each step)."""
        try:
            n = operator.index(n)
        except TypeError:
            raise ValueError(f"step count must be a whole number, got {n!r}") from None
        if n < 0:
            raise ValueError(f"step count must be >= 0, got {n}")
        roll_t, pitch_t, yaw_t = self._trim_offsets
        set_ail, set_elev, set_rud = self._set_commands
        set_throttles = self._set_throttles
        rate = self._faults["SIM_ACT_RATE"]
        max_move = rate * self.dt_s
        act, history, lag = self._actuator, self._history, -1 - self._delay_steps
        command, run, brake_now = self._command, self._fdm.run, self._brake
        for _ in range(n):
            history.append(command)
            target = history[lag]
            if rate > 0:
                for i in range(3):
                    d = target[i] - act[i]
                    act[i] += max(-max_move, min(max_move, d))
            else:
                act[0], act[1], act[2] = target[0], target[1], target[2]
            act[3] = throttle = target[3]
            brake = 1.0 if throttle <= 0.0 else 0.0
            if brake != brake_now:
                for node in self._brake_nodes:
                    node.set_double_value(brake)
                self._brake = brake_now = brake
            set_ail(act[0] - roll_t)
            set_elev(-act[1] - pitch_t)
            set_rud(-act[2] - yaw_t)
            for set_throttle in set_throttles:
                set_throttle(throttle)
            if not run():
                raise RuntimeError(f"JSBSim stopped at t = {self._fdm.get_sim_time():.3f} s")
            self._steps += 1
        if n and not all(map(math.isfinite, _HEALTH_OF(self._read()))):
            raise RuntimeError(f"JSBSim state of {self.aircraft!r} became non-finite at "
                               f"t = {self._fdm.get_sim_time():.3f} s")

    def _surfaces(self) -> Controls:
        act = self._actuator
        return Controls(*[sign * get() if get is not None else float(act[i])
                          for i, sign, get in self._surface_reads])

    def state(self) -> AircraftState:
        """Measured state: gyro noise and bias, airspeed noise, baro noise applied."""
        values = self._read()
        return measured_state(values, self._fdm.get_sim_time(), self._faults,
                              self._noise.at(self._steps), self._surfaces_read, self.on_ground())

    def on_ground(self) -> bool:
        """Weight on a wheel or any structure contact point touching the ground."""
        return any(node.get_double_value() > 0.5 for node in self._wow_nodes)

    def faults(self) -> dict[str, FaultSpec]:
        """Every fault of :data:`plant_bridge.faults.FAULTS`, by parameter name."""
        return dict(FAULTS)

    def set_fault(self, name: str, value: float) -> None:
        """Set one fault now (``ValueError`` for an unknown name or a bad value)."""
        value = self._fault_set.set(name, value)
        self._truth_cache = None
        self._read_step = -1
        if name == "SIM_ACT_DELAY":
            self._delay_steps = round(value / self.dt_s)

    def truth(self) -> dict[str, float]:
        """True state, wind, mass properties, surface positions and every fault in force: one
        dict per integration step and fault setting (the same object until either changes; read
        it, do not change it)."""
        if self._truth_cache is not None and self._truth_cache[0] == self._steps:
            return self._truth_cache[1]
        values = self._read()
        truth = true_state(values, self._fdm.get_sim_time(), self._surfaces_read,
                           self._actuator, self._faults, self._cg_ref_in[0])
        self._truth_cache = (self._steps, truth)
        return truth

    # --- analysis -----------------------------------------------------------------------------

    def linearize(self) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
        """JSBSim's FGLinearization at the current state (``plant_bridge.jsbsim_trim``)."""
        self._read_step, self._truth_cache = -1, None
        return linearize(self._fdm, self.dt_s)
