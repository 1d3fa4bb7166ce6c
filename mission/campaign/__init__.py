"""``mission campaign SPEC.toml``: many flights of one scenario, swept or sampled, each one full
closed loop (plant-bridge and companion exchanging the same MAVLink bytes as ``mission fly``,
lockstep), in parallel processes on this machine or on a Dask cluster. A case's two sides run
in one process over the in-memory byte pipe (``mission.pipe_flight``; a lockstep flight gives
the same results as over UDP, tested) unless the spec says ``transport = "udp"`` (two
processes over loopback UDP, as ``mission fly``).

The spec (TOML, checked on load: a bad one stops with one line naming file, key, expectation)::

    name = "example"
    scenario = "default.toml"   # base scenario: beside the spec, else mission/scenarios;
                                # default the shipped default
    seed = 1                    # campaign seed: the random draws and each case's plant seed
    metrics = ["bank_rms_after_deg", "disengagements"]   # keys of fly()'s results.json
    fault_entry = 0             # which [[fault]] of the base the fault_* axes change
    transport = "pipe"          # "pipe" (one process a case) or "udp" (two processes)
    [sweep]                     # axes swept: every combination (a grid)
    law = ["nominal", "ir_mrac"]
    fault_value = [0.3, 0.6]
    [sample]                    # axes drawn at random, uniform in [lo, hi], ``count`` draws
    count = 3
    act_delay_s = [0.0, 0.08]

Axes (:data:`AXES`): ``law`` (swept only), ``fault_value`` / ``fault_t_s`` (value and onset of
the base scenario's [[fault]] entry ``fault_entry``; the [metrics] fault_t_s, where the
``*_before`` / ``*_after`` metrics split, follows the onset), ``act_delay_s`` (SIM_ACT_DELAY as
a fault at t = 0), ``input_delay_s`` (the controller file's ``[actuators] input_delay_s``, the
delay the companion assumes between its commands and the surfaces: each case flies a copy of the
controller file with it set, ``<case id>/controller.toml``), ``wind_mps`` / ``wind_dir_deg``
(SIM_WIND_SPD / SIM_WIND_DIR at t = 0), ``turbulence`` (SIM_TURB at t = 0, an integer severity),
``seed`` (the plant's ``--seed``: turbulence and sensor noise), ``airspeed_mps`` (the [aircraft]
trim airspeed; every [[command]] airspeed_mps is shifted by the same amount, so the aircraft is
asked to hold the speed it was trimmed at. The controller file is designed at one airspeed: away
from it the laws fly an off-design aircraft, which is the point of this axis), ``duration_s``;
and any plant parameter a scenario's [[fault]] can set, by its name (``plant_bridge.faults``:
``SIM_GYR_NOISE = [0.0, 0.01]``; the link impairments ``SIM_LINK_LAT_MS`` ...), set at t = 0
in each case (one axis per parameter: ``act_delay_s`` and ``SIM_ACT_DELAY`` together are an
error). An unknown axis is an error.

Cases, deterministic (from the spec only): the grid of the swept axes other than ``law``, times
the ``count`` draws of the sampled ones (``numpy.random.default_rng(seed)``, axes in the order
of :data:`AXES`, then the plant parameters by name), times the laws. Each grid-and-draw point
has one plant seed, ``default_rng([seed, point index])`` (unless ``seed`` is an axis), shared
by its laws so that
the laws meet the same gusts. A case's id is a hash of its law, its axis values, its plant
seed, the base scenario's text, its controller file's text and ``fault_entry``: the same case
in any campaign (or margin search) over the same base has the same id.

Output, ``DIR`` (default ``runs/campaigns/<name>/``): ``cases.csv`` (one row per case, appended
and flushed as each case ends, so that a rerun of an interrupted campaign runs only the cases
missing from it), ``<case id>/`` (the case's scenario.toml and its flight's logs and
results.json), ``campaign.json`` (the case list) and the plots ``<metric>_vs_<axis>.png`` (one
line per law). A case whose flight fails is a row with its one-line error in ``status`` (and
no metrics): it is not rerun. A progress line with an ETA goes to stderr. SIGTERM (or Ctrl-C)
stops the campaign: each worker stops its flight (both processes) and exits, the rows written
stay; the workers of a SIGKILLed campaign notice within 0.5 s and do the same.

On a Dask cluster (``--scheduler``) each case is one task (``run_case``); the rows come back to
this process, which alone writes cases.csv, while each case's logs are written by the worker
under ``DIR/<case id>/``: on a cluster of several machines ``DIR`` should be a shared path (and
the project installed on every worker). The scheduler is reached before anything is written: an
unreachable one is one line (``CampaignError``), ``DIR`` untouched.

A case is flown by ``case_flight.fly_case``, i.e. ``mission.fly.fly`` with the plant's seed.

The package by responsibility: ``spec`` (the spec, its axes), ``cases`` (the cases, their
scenarios), ``case_flight`` (flying one), ``case_log`` (cases.csv), ``progress``,
``executors`` (pool, Dask), ``plots``, ``run`` (``run_campaign``), ``cli``.
"""

from .case_flight import run_case
from .cases import Case, base_digest, cases_of
from .cli import add_campaign_parser
from .executors import CaseRunner
from .run import CampaignResult, run_campaign
from .spec import AXES, CampaignError, CampaignSpec, load_spec

__all__ = ["AXES", "CampaignError", "CampaignResult", "CampaignSpec", "Case", "CaseRunner",
           "add_campaign_parser", "base_digest", "cases_of", "load_spec", "run_campaign",
           "run_case"]
