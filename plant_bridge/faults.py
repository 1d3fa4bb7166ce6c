"""The fault set of the JSBSim plant, as ArduPilot-style ``SIM_*`` parameters, and the model copy
that carries the aerodynamic and mass faults.

Faults and uncertainty are injected in the plant, never in the controller
(docs/architecture.md). Each one is a :class:`~plant_bridge.aircraft.FaultSpec`;
:func:`check_fault` is the one gate every value passes (unknown name, non-finite or out-of-range
value -> ``ValueError``), because JSBSim itself silently creates an unknown property and
silently ignores writes to ``aero/coefficient/*``.

========================  ======  ===============  =============================================
name                      unit    range            how it is applied
========================  ======  ===============  =============================================
SIM_AIL_LOSS              -       0 .. 1           aerodynamic: every aero function that reads an
SIM_ELEV_LOSS             -       0 .. 1           aileron / elevator / rudder deflection is
SIM_RUD_LOSS              -       0 .. 1           scaled by (1 - loss) (see below)
SIM_ROLL_MOM              N m     +-1e6            body moment about x (right wing down positive)
SIM_PITCH_MOM             N m     +-1e6            body moment about y (nose up positive)
SIM_YAW_MOM               N m     +-1e6            body moment about z (nose right positive)
SIM_FRC_X / _Y / _Z       N       +-1e6            body force (x fwd, y right, z down) at the CG
SIM_MASS_ADD              kg      0 .. 1e4         point mass at the CG of the loaded aircraft
SIM_CG_X                  m       -1 .. 1          CG moved along body x (forward positive), mass
                                                   and inertia unchanged (point-mass pair, below)
SIM_ACT_DELAY             s       0 .. 1           transport delay of all four commands, a FIFO
                                                   at the integration rate (rounded to steps;
                                                   a live change replays the buffered commands)
SIM_ACT_RATE              1/s     0 .. 100         rate limit of the three surface commands, in
                                                   normalized units per second; 0 = none
SIM_GYR_NOISE             rad/s   0 .. 1           white noise (std) on p, q, r of ``state()``
SIM_GYR_BIAS_X / _Y / _Z  rad/s   +-1              constant bias on p, q, r of ``state()``
SIM_ASPD_NOISE            m/s     0 .. 20          white noise (std) on airspeed of ``state()``
SIM_BARO_NOISE            m       0 .. 100         white noise (std) on both altitudes of
                                                   ``state()`` (the climb rate is left clean)
SIM_WIND_SPD              m/s     0 .. 50          steady wind speed (JSBSim NED wind)
SIM_WIND_DIR              deg     0 .. 360         direction the wind blows *from* (ArduPilot)
SIM_TURB                  -       0 .. 7 integer   JSBSim MIL-F-8785C ("milspec") turbulence
                                                   severity index; 0 = off
========================  ======  ===============  =============================================

Loss of effectiveness, decision. The model copy multiplies each affected aero function by the new
property ``fault/<surface>-effectiveness`` (= 1 - loss) when the deflection enters the function
once as a direct factor of its top-level ``<product>`` (the usual linear derivative
``qbar S b Cl_da da``: the moment itself is scaled, exactly). Where the deflection is nested
(``abs``, a table lookup) the function instead reads a scaled *effective deflection*, so that a
static term tabulated together with the deflection is not scaled too. All aero axes are treated
(moments and forces: a damaged surface loses its lift and drag with its moment); functions outside
the aero axes (flight control systems) are untouched. A surface with no such function makes its
loss fault raise when set.

SIM_CG_X, decision. JSBSim has no settable CG. The copy holds a pair of point masses placed by
the plant: ``+M`` at the loaded CG plus ``dx`` and ``-M`` at the loaded CG, ``M`` the aircraft's
mass. Their sum is zero, so the mass is unchanged; the CG moves by exactly ``dx``; and, with the
parallel-axis terms JSBSim adds for the empty weight, the inertia about the new CG stays nearly
unchanged (measured: < 0.6 % of the largest inertia entry for dx = -0.3 m on c172p and F4N): the
mass distribution is translated by ``dx`` relative to the aerodynamics, which is what a CG shift
is.

SIM_TURB severity index (JSBSim ``atmosphere/turbulence/milspec/severity``, the probability of
exceedance curves of MIL-F-8785C figure 7): JSBSim's reference values are 3 light, 4 moderate,
6 severe; the wind at 20 ft AGL (used below 1000 ft) is set to 15 kt for 1-3, 30 kt for 4-5 and
45 kt for 6-7 (the matching MIL-F-8785C light / moderate / severe values). Reproducible through
``atmosphere/randomseed`` = the plant's seed.
"""

from __future__ import annotations

import copy
import difflib
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from plant_bridge.aircraft import FaultSpec

_LOSS_DOC = (
    "fraction of {0} effectiveness lost (0 healthy, 1 none left); every aerodynamic function "
    "of the {0} deflection is scaled by (1 - loss)"
)

FAULTS: dict[str, FaultSpec] = {
    spec.name: spec
    for spec in (
        FaultSpec("SIM_AIL_LOSS", 0.0, 0.0, 1.0, _LOSS_DOC.format("aileron")),
        FaultSpec("SIM_ELEV_LOSS", 0.0, 0.0, 1.0, _LOSS_DOC.format("elevator")),
        FaultSpec("SIM_RUD_LOSS", 0.0, 0.0, 1.0, _LOSS_DOC.format("rudder")),
        FaultSpec("SIM_ROLL_MOM", 0.0, -1e6, 1e6, "added body roll moment, N m, right wing down +"),
        FaultSpec("SIM_PITCH_MOM", 0.0, -1e6, 1e6, "added body pitch moment, N m, nose up +"),
        FaultSpec("SIM_YAW_MOM", 0.0, -1e6, 1e6, "added body yaw moment, N m, nose right +"),
        FaultSpec("SIM_FRC_X", 0.0, -1e6, 1e6, "added body force along x (forward), N, at CG"),
        FaultSpec("SIM_FRC_Y", 0.0, -1e6, 1e6, "added body force along y (right), N, at CG"),
        FaultSpec("SIM_FRC_Z", 0.0, -1e6, 1e6, "added body force along z (down), N, at CG"),
        FaultSpec("SIM_MASS_ADD", 0.0, 0.0, 1e4, "added point mass at the loaded CG, kg"),
        FaultSpec("SIM_CG_X", 0.0, -1.0, 1.0, "CG shift along body x (forward +), m, mass kept"),
        FaultSpec("SIM_ACT_DELAY", 0.0, 0.0, 1.0, "actuator transport delay of all commands, s"),
        FaultSpec("SIM_ACT_RATE", 0.0, 0.0, 100.0, "surface rate limit, normalized/s, 0 = none"),
        FaultSpec("SIM_GYR_NOISE", 0.0, 0.0, 1.0, "gyro white noise std on p, q, r, rad/s"),
        FaultSpec("SIM_GYR_BIAS_X", 0.0, -1.0, 1.0, "gyro bias on p, rad/s"),
        FaultSpec("SIM_GYR_BIAS_Y", 0.0, -1.0, 1.0, "gyro bias on q, rad/s"),
        FaultSpec("SIM_GYR_BIAS_Z", 0.0, -1.0, 1.0, "gyro bias on r, rad/s"),
        FaultSpec("SIM_ASPD_NOISE", 0.0, 0.0, 20.0, "airspeed white noise std, m/s"),
        FaultSpec("SIM_BARO_NOISE", 0.0, 0.0, 100.0, "barometric altitude white noise std, m"),
        FaultSpec("SIM_WIND_SPD", 0.0, 0.0, 50.0, "steady wind speed, m/s"),
        FaultSpec("SIM_WIND_DIR", 0.0, 0.0, 360.0, "direction the wind blows from, deg"),
        FaultSpec("SIM_TURB", 0.0, 0.0, 7.0,
                  "milspec turbulence severity 0..7: 0 off, 3 light, 4 moderate, 6 severe"),
    )
}

INTEGER_FAULTS = frozenset({"SIM_TURB"})
"""Faults whose value must be a whole number."""

SURFACE_LOSS_FAULTS = {"SIM_AIL_LOSS": "aileron", "SIM_ELEV_LOSS": "elevator",
                       "SIM_RUD_LOSS": "rudder"}

MOMENT_FAULTS = {"SIM_ROLL_MOM": "roll", "SIM_PITCH_MOM": "pitch", "SIM_YAW_MOM": "yaw"}
FORCE_FAULTS = {"SIM_FRC_X": "x", "SIM_FRC_Y": "y", "SIM_FRC_Z": "z"}

def check_fault(name: str, value: float) -> float:
    """Return ``value`` as a float if ``name`` is a known fault and ``value`` is in its range.

    Raises ``ValueError`` naming the parameter and what was expected (with a close match for a
    misspelt name), never lets a bad value reach JSBSim.
    """
    spec = FAULTS.get(name)
    if spec is None:
        close = difflib.get_close_matches(str(name), FAULTS, n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        raise ValueError(f"unknown fault parameter {name!r}{hint}; known: {', '.join(FAULTS)}")
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name}: expected a finite number, got {number}")
    if not spec.minimum <= number <= spec.maximum:
        raise ValueError(
            f"{name}: {number:g} is out of range [{spec.minimum:g}, {spec.maximum:g}] ({spec.doc})"
        )
    if name in INTEGER_FAULTS and number != round(number):
        raise ValueError(f"{name}: expected a whole number, got {number:g}")
    return number


# --- the instrumented model copy -------------------------------------------------------------

EFFECTIVENESS_PROPERTY = "fault/{surface}-effectiveness"
MOMENT_MAGNITUDE_PROPERTY = "external_reactions/fault-moment-{axis}/magnitude-lbsft"
FORCE_MAGNITUDE_PROPERTY = "external_reactions/fault-force-{axis}/magnitude"
POINT_MASS_NAMES = ("fault-mass-add", "fault-cg-ballast-moved", "fault-cg-ballast-removed")

_SURFACE_PATTERNS = {
    "aileron": re.compile(r"aileron.*pos"),
    "elevator": re.compile(r"elevator.*pos"),
    "rudder": re.compile(r"rudder.*pos"),
}
_AXIS_DIRECTIONS = {"x": (1, 0, 0), "y": (0, 1, 0), "z": (0, 0, 1),
                    "roll": (1, 0, 0), "pitch": (0, 1, 0), "yaw": (0, 0, 1)}


@dataclass
class InstrumentedModel:
    """What :func:`write_instrumented_copy` changed, for truth reports and error messages."""

    xml_path: Path
    scaled_functions: dict[str, list[str]] = field(default_factory=dict)
    """Per surface, the aero functions multiplied by the effectiveness property."""
    rerouted_functions: dict[str, list[str]] = field(default_factory=dict)
    """Per surface, the aero functions that read the scaled effective deflection instead."""
    point_mass_index: dict[str, int] = field(default_factory=dict)
    """Index of each added point mass in JSBSim's ``inertia/pointmass-*[i]`` properties."""
    removed_outputs: int = 0

    def surfaces_with_loss(self) -> set[str]:
        """Surfaces whose loss of effectiveness is wired into the aerodynamics."""
        return {s for s in _SURFACE_PATTERNS
                if self.scaled_functions.get(s) or self.rerouted_functions.get(s)}


def _vector(tag: str, xyz: tuple[float, float, float], unit: str | None = None) -> ET.Element:
    element = ET.Element(tag, {"unit": unit} if unit else {})
    for axis, value in zip("xyz", xyz, strict=True):
        ET.SubElement(element, axis).text = f" {value} "
    return element


def _surface_of(property_name: str) -> str | None:
    for surface, pattern in _SURFACE_PATTERNS.items():
        if pattern.search(property_name):
            return surface
    return None


def _instrument_function(function: ET.Element, model: InstrumentedModel,
                         effective: dict[str, str]) -> None:
    """Scale one aero function by the effectiveness of each surface whose deflection it reads."""
    name = function.get("name", "?")
    body = [child for child in function if child.tag != "description"]
    if len(body) != 1:
        return
    top = body[0]
    by_surface: dict[str, list[ET.Element]] = {}
    for prop in function.iter("property"):
        surface = _surface_of((prop.text or "").strip())
        if surface:
            by_surface.setdefault(surface, []).append(prop)
    for surface, props in by_surface.items():
        factor = EFFECTIVENESS_PROPERTY.format(surface=surface)
        if top.tag == "product" and len(props) == 1 and props[0] in list(top):
            ET.SubElement(top, "property").text = factor
            model.scaled_functions.setdefault(surface, []).append(name)
            continue
        for prop in props:
            source = (prop.text or "").strip()
            if source not in effective:
                effective[source] = f"fault/effective/{source.replace('/', '-')}"
            prop.text = effective[source]
        model.rerouted_functions.setdefault(surface, []).append(name)


def write_instrumented_copy(source_xml: Path, out_dir: Path, model_name: str) -> InstrumentedModel:
    """Write ``out_dir/<model_name>/<model_name>.xml``: ``source_xml`` with the fault hooks.

    The copy removes the top-level ``<output>`` directives (so that nothing is written or opened
    by the model), wraps the aero functions (module docstring), adds the fault moments and forces
    as body-frame ``external_reactions`` and the three fault point masses (weight 0). Every other
    entry of the source folder is linked, not copied; the installed package is never edited.
    """
    try:
        tree = ET.parse(source_xml)
    except ET.ParseError as error:
        raise ValueError(f"{source_xml}: not a readable JSBSim aircraft XML ({error})") from None
    root = tree.getroot()
    if root.tag != "fdm_config":
        raise ValueError(f"{source_xml}: not a JSBSim aircraft (root element <{root.tag}>)")
    model = InstrumentedModel(xml_path=out_dir / model_name / f"{model_name}.xml")

    for output in root.findall("output"):
        root.remove(output)
        model.removed_outputs += 1

    aero = root.find("aerodynamics")
    if aero is not None and aero.get("file"):
        aero_file = source_xml.parent / f"{aero.get('file')}.xml"
        if not aero_file.exists():
            aero_file = source_xml.parent / aero.get("file", "")
        included = ET.parse(aero_file).getroot()
        index = list(root).index(aero)
        root.remove(aero)
        aero = copy.deepcopy(included)
        root.insert(index, aero)
    if aero is not None:
        effective: dict[str, str] = {}
        for axis in aero.findall("axis"):
            for function in axis.findall("function"):
                _instrument_function(function, model, effective)
        for position, surface in enumerate(_SURFACE_PATTERNS):
            declaration = ET.Element("property", {"value": "1.0"})
            declaration.text = EFFECTIVENESS_PROPERTY.format(surface=surface)
            aero.insert(position, declaration)
        for offset, (source, target) in enumerate(effective.items()):
            function = ET.Element("function", {"name": target})
            product = ET.SubElement(function, "product")
            ET.SubElement(product, "property").text = source
            surface = _surface_of(source)
            ET.SubElement(product, "property").text = EFFECTIVENESS_PROPERTY.format(
                surface=surface)
            aero.insert(len(_SURFACE_PATTERNS) + offset, function)

    mass = root.find("mass_balance")
    if mass is None:
        raise ValueError(f"{source_xml}: no <mass_balance> section")
    cg = mass.find("location[@name='CG']")
    cg_xyz = (0.0, 0.0, 0.0)
    cg_unit = "IN"
    if cg is not None:
        cg_unit = cg.get("unit", "IN")
        cg_xyz = tuple(float((cg.findtext(a) or "0").strip()) for a in "xyz")  # type: ignore[assignment]
    existing = len(mass.findall("pointmass"))
    for offset, name in enumerate(POINT_MASS_NAMES):
        pointmass = ET.SubElement(mass, "pointmass", {"name": name})
        ET.SubElement(pointmass, "weight", {"unit": "LBS"}).text = " 0.0 "
        pointmass.append(_vector("location", cg_xyz, cg_unit))
        model.point_mass_index[name] = existing + offset

    reactions = root.find("external_reactions")
    if reactions is None:
        reactions = ET.Element("external_reactions")
        root.insert(list(root).index(mass) + 1, reactions)
    for axis in ("x", "y", "z"):
        force = ET.SubElement(reactions, "force", {"name": f"fault-force-{axis}",
                                                   "frame": "BODY", "unit": "LBS"})
        force.append(_vector("location", cg_xyz, cg_unit))
        force.append(_vector("direction", _AXIS_DIRECTIONS[axis]))
    for axis in ("roll", "pitch", "yaw"):
        moment = ET.SubElement(reactions, "moment", {"name": f"fault-moment-{axis}",
                                                     "frame": "BODY", "unit": "LBSFT"})
        moment.append(_vector("direction", _AXIS_DIRECTIONS[axis]))

    folder = model.xml_path.parent
    folder.mkdir(parents=True)
    for entry in source_xml.parent.iterdir():
        if entry.name != source_xml.name:
            (folder / entry.name).symlink_to(entry.resolve())
    tree.write(model.xml_path, encoding="utf-8", xml_declaration=True)
    return model
