"""``mission campaign``: cases flown as full closed loops (plant-bridge and companion over the
in-memory pipe, and over UDP on 127.0.0.1: the same rows; lockstep), in a process pool and on a
local Dask cluster; cases.csv resumed after a kill; bad specs and an unreachable scheduler are
one line. Flights are 8 s of sim time."""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
import tomllib
from pathlib import Path

import pytest

from companion.config import ConfigError
from mission.campaign import add_campaign_parser, cases_of, load_spec, run_campaign

ROOT = Path(__file__).resolve().parents[2]

METRICS = ["bank_rms_before_deg", "bank_rms_after_deg", "disengagements"]


def write_spec(folder: Path, sweep: str, name: str = "t", extra: str = "") -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    spec = folder / "spec.toml"
    spec.write_text(textwrap.dedent(f"""
        name = "{name}"
        scenario = "short.toml"  # mission/scenarios/short.toml
        seed = 5
        metrics = {METRICS!r}
        {extra}
        [sweep]
        """).replace("'", '"') + sweep)
    return spec


def read_rows(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def without_wall(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return sorted(({k: v for k, v in r.items() if k != "wall_s"} for r in rows),
                  key=lambda r: r["case_id"])


FOUR = 'law = ["nominal", "ir_mrac"]\nact_delay_s = [0.0, 0.04]\n'


@pytest.fixture(scope="module")
def pool_campaign(tmp_path_factory: pytest.TempPathFactory):
    folder = tmp_path_factory.mktemp("pool")
    spec = write_spec(folder, FOUR)
    return spec, run_campaign(spec, folder / "out", workers=2, echo=False)


def test_four_cases_on_two_workers_write_their_metrics(pool_campaign) -> None:
    spec, result = pool_campaign
    rows = read_rows(result.out_dir / "cases.csv")
    assert result.flights_run == 4 and len(rows) == 4
    assert {(r["law"], float(r["act_delay_s"])) for r in rows} == {
        (law, d) for law in ("nominal", "ir_mrac") for d in (0.0, 0.04)}
    for r in rows:
        assert r["status"] == "ok", r
        assert r["disengagements"] == "0"
        # a healthy 20 deg bank step with at most 40 ms of delay and a 40 % aileron loss:
        # the laws track their reference model to within 2 deg RMS (measured ~0.1-0.3 deg)
        for m in ("bank_rms_before_deg", "bank_rms_after_deg"):
            assert math.isfinite(float(r[m])) and float(r[m]) < 2.0, r
        assert (result.out_dir / r["case_id"] / "scenario.toml").is_file()
        assert (result.out_dir / r["case_id"] / "results.json").is_file()
    # the two laws of one delay met the same plant seed
    seeds = {}
    for r in rows:
        seeds.setdefault(r["act_delay_s"], set()).add(r["plant_seed"])
    assert all(len(s) == 1 for s in seeds.values())
    assert {p.name for p in result.plots} == {f"{m}_vs_act_delay_s.png" for m in METRICS}
    assert all(p.stat().st_size > 1000 for p in result.plots)


def test_local_dask_cluster_gives_the_pool_results(pool_campaign, tmp_path: Path) -> None:
    from dask.distributed import LocalCluster

    spec, pool = pool_campaign
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        dask = run_campaign(spec, tmp_path / "dask", scheduler=cluster.scheduler_address,
                            echo=False, plots=False)
    assert dask.flights_run == 4
    # lockstep flights are deterministic: every column but the wall time is identical
    assert without_wall(read_rows(dask.out_dir / "cases.csv")) == \
        without_wall(read_rows(pool.out_dir / "cases.csv"))


def test_cases_over_udp_give_the_pipe_results(pool_campaign, tmp_path: Path) -> None:
    spec, pool = pool_campaign  # flown over the in-memory pipe, the default
    udp_spec = write_spec(tmp_path, FOUR, extra='transport = "udp"')
    udp = run_campaign(udp_spec, tmp_path / "udp", workers=2, echo=False, plots=False)
    assert udp.flights_run == 4 and load_spec(udp_spec).transport == "udp"
    # two processes over loopback UDP fly the same frames as one process over the pipe (the
    # case ids are equal too: the transport is not part of a case)
    assert without_wall(read_rows(udp.out_dir / "cases.csv")) == \
        without_wall(read_rows(pool.out_dir / "cases.csv"))
    timing = (udp.out_dir / read_rows(udp.out_dir / "cases.csv")[0]["case_id"] / "timing.json")
    assert '"transport": "udp"' in timing.read_text()


def test_input_delay_axis_flies_a_controller_copy_with_it(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    import tomllib

    spec = write_spec(tmp_path, 'law = ["ir_mrac"]\nact_delay_s = [0.05]\n'
                                'input_delay_s = [0.0, 0.05]\n')
    monkeypatch.chdir(tmp_path)  # a relative output folder, as the command line's default
    result = run_campaign(spec, Path("out"), workers=2, echo=False, plots=False)
    rows = {float(r["input_delay_s"]): r for r in result.rows}
    assert set(rows) == {0.0, 0.05} and all(r["status"] == "ok" for r in rows.values()), rows
    for delay, r in rows.items():
        folder = result.out_dir / r["case_id"]
        scenario = tomllib.loads((folder / "scenario.toml").read_text())
        assert scenario["controller"]["file"] == str((folder / "controller.toml").resolve())
        controller = tomllib.loads((folder / "controller.toml").read_text())
        assert controller["actuators"]["input_delay_s"] == delay
    # 50 ms of actuator delay: IR-MRAC assuming it tracks the 20 deg bank step better
    # (measured 0.214 against 0.252 deg RMS: with 0 the delay is not told, and the margin
    # gate's prior flies the last band's cautious gains until it is measured; 0.34 with the
    # file's gains; lockstep flights are deterministic; tests/companion/test_input_delay.py
    # has the long closed-loop claim)
    before = {d: float(r["bank_rms_before_deg"]) for d, r in rows.items()}
    assert before[0.05] < 0.9 * before[0.0]
    bad = write_spec(tmp_path / "bad", 'input_delay_s = [0.0, 0.9]\n')
    with pytest.raises(ConfigError, match="sweep.input_delay_s: expected a delay in 0..0.5"):
        load_spec(bad)


def test_bad_transport_is_one_line(tmp_path: Path) -> None:
    spec = write_spec(tmp_path, FOUR, extra='transport = "pigeon"')
    with pytest.raises(ConfigError, match="transport: expected one of udp, pipe"):
        load_spec(spec)


def processes_naming(text: str) -> list[int]:
    """Pids whose command line holds ``text`` (a campaign's workers and flights name its
    folder)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if text in (entry / "cmdline").read_bytes().decode(errors="replace"):
                    pids.append(int(entry.name))
            except OSError:
                pass
    return pids


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGKILL], ids=["SIGTERM", "SIGKILL"])
def test_killed_campaign_resumes_with_the_missing_cases_only(tmp_path: Path, sig: int) -> None:
    spec = write_spec(tmp_path, 'law = ["ir_mrac"]\nact_delay_s = [0.0, 0.02, 0.04]\n')
    out = tmp_path / "out"
    script = ("import sys, argparse; from mission.campaign import add_campaign_parser; "
              "p = argparse.ArgumentParser(); add_campaign_parser(p.add_subparsers()); "
              "a = p.parse_args(sys.argv[1:]); sys.exit(a.func(a))")
    workers = "1" if sig == signal.SIGTERM else "2"
    proc = subprocess.Popen([sys.executable, "-c", script, "campaign", str(spec), "--workers",
                             workers, "--out", str(out)], cwd=ROOT, stderr=subprocess.PIPE,
                            text=True)
    csv_path = out / "cases.csv"
    deadline = time.monotonic() + 90
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if csv_path.is_file() and len(read_rows(csv_path)) >= 1:
                break
            time.sleep(0.2)
        assert proc.poll() is None, proc.stderr.read()
        os.kill(proc.pid, sig)
        assert proc.wait(30) == (128 + sig if sig == signal.SIGTERM else -sig)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    # the workers and their flights end with the campaign (SIGKILL: each worker notices its
    # parent is gone within 0.5 s and stops its flight, which takes a few seconds)
    deadline = time.monotonic() + 45
    while processes_naming(str(out)) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert processes_naming(str(out)) == []
    before = read_rows(csv_path)
    assert 1 <= len(before) < 3
    rerun = run_campaign(spec, out, workers=2, echo=False, plots=False)
    after = read_rows(csv_path)
    assert rerun.flights_run == 3 - len(before)  # only the missing cases were flown
    assert len(after) == 3 and len({r["case_id"] for r in after}) == 3
    assert after[:len(before)] == before  # the rows already written are kept as they were
    assert all(r["status"] == "ok" for r in after)


def _cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str]]:
    p = argparse.ArgumentParser()
    add_campaign_parser(p.add_subparsers())
    args = p.parse_args(argv)
    code = args.func(args)
    return code, capsys.readouterr().err.strip().splitlines()


@pytest.mark.parametrize(("sweep", "extra", "key"), [
    ("wing_span = [1.0, 2.0]\n", "", "sweep.wing_span"),
    ("act_delay_s = [0.0, 2.0]\n", "", "sweep.act_delay_s"),
    ("law = [\"nominal\", \"pid\"]\n", "", "sweep.law"),
    ("law = [\"nominal\"]\n", "[sample]\nlaw = [0, 1]\ncount = 2\n", "sample.law"),
    ("SIM_GYR_NOIS = [0.0]\n", "", "did you mean SIM_GYR_NOISE?"),  # a misspelt parameter
    ("SIM_GYR_NOISE = [0.0, 5.0]\n", "", "sweep.SIM_GYR_NOISE"),  # out of its range
    ("SIM_TURB = [1.5]\n", "", "sweep.SIM_TURB"),  # an integer parameter
    ("act_delay_s = [0.0]\n", "[sample]\ncount = 1\nSIM_ACT_DELAY = [0.0, 0.1]\n",
     "sample.SIM_ACT_DELAY"),  # one parameter set by two axes
])
def test_bad_spec_is_one_line_naming_the_key(tmp_path: Path, capsys, sweep: str, extra: str,
                                             key: str) -> None:
    text = sweep if not extra else sweep + extra
    spec = write_spec(tmp_path, text)
    with pytest.raises(ConfigError) as err:
        load_spec(spec)
    assert key in str(err.value) and str(spec) in str(err.value)
    code, lines = _cli(["campaign", str(spec), "--out", str(tmp_path / "o")], capsys)
    assert code == 2 and len(lines) == 1 and key in lines[0]
    assert not (tmp_path / "o").exists()


def test_unreachable_scheduler_is_one_line_and_keeps_the_folder(tmp_path: Path,
                                                                 capsys) -> None:
    spec = write_spec(tmp_path, FOUR)
    out = tmp_path / "out"
    out.mkdir()
    (out / "cases.csv").write_text("kept\n")
    code, lines = _cli(["campaign", str(spec), "--out", str(out), "--scheduler",
                        "tcp://127.0.0.1:1"], capsys)
    assert code == 2 and len(lines) == 1
    assert "tcp://127.0.0.1:1" in lines[0] and lines[0].startswith("mission campaign: error:")
    assert sorted(p.name for p in out.iterdir()) == ["cases.csv"]
    assert (out / "cases.csv").read_text() == "kept\n"


def test_cases_are_derived_from_the_spec_only(tmp_path: Path) -> None:
    spec = write_spec(tmp_path, 'law = ["nominal", "ir_mrac"]\n',
                      extra="")
    spec.write_text(spec.read_text() + "[sample]\ncount = 3\nact_delay_s = [0.0, 0.1]\n"
                    "turbulence = [0, 4]\n")
    a, b = cases_of(load_spec(spec)), cases_of(load_spec(spec))
    assert [c.case_id for c in a] == [c.case_id for c in b] and len(a) == 6
    assert len({c.case_id for c in a}) == 6
    for law_pair in zip(a[::2], a[1::2], strict=True):  # both laws of a draw: same plant
        assert law_pair[0].values == law_pair[1].values
        assert law_pair[0].seed == law_pair[1].seed
    assert all(0.0 <= c.value("act_delay_s") <= 0.1 and c.value("turbulence") in range(5)
               for c in a)
    spec.write_text(spec.read_text().replace("seed = 5", "seed = 6"))
    assert [c.case_id for c in cases_of(load_spec(spec))] != [c.case_id for c in a]


def test_margin_flight_and_criterion(tmp_path: Path, monkeypatch) -> None:
    from mission.margin import holds, margin_scenario
    from mission.scenario import load_scenario

    scn = load_scenario(margin_scenario("c172p", tmp_path, 40.0))
    assert scn.duration_s == 40.0 and scn.aircraft == "c172p"
    monkeypatch.chdir(tmp_path)  # mission margin's default --out is relative to the cwd
    assert load_scenario(margin_scenario("c172p", Path("runs/m"), 40.0)).aircraft == "c172p"
    assert abs(scn.airspeed_mps - 50.0) < 0.01  # the shipped design's trim airspeed
    with pytest.raises(ConfigError, match="aircraft"):
        margin_scenario("wright_flyer", tmp_path)
    ok = {"status": "ok", "disengagements": "0", "bank_rms_after_deg": "0.2",
          "engaged_fraction": "1.0"}
    assert holds(ok, 5.0)
    assert not holds({**ok, "bank_rms_after_deg": "14.5"}, 5.0)  # a limit cycle
    assert not holds({**ok, "disengagements": "1"}, 5.0)  # divergence: envelope disengage
    assert not holds({**ok, "status": "error: companion exited"}, 5.0)
    assert not holds({**ok, "bank_rms_after_deg": ""}, 5.0)  # never engaged after 5 s


def test_a_case_scenario_reads_back_as_written(tmp_path: Path) -> None:
    """The case's scenario.toml (mission's one TOML writer, ``companion.dataclass_toml``):
    the tables and both arrays of tables ([[command]], [[fault]]) read back as the document,
    and the scenario loads."""
    import tomllib

    from companion.dataclass_toml import dumps
    from mission.campaign.cases import case_scenario
    from mission.scenario import load_scenario

    spec = load_spec(write_spec(tmp_path, 'law = ["nominal"]\nact_delay_s = [0.03]\n'
                                          'fault_value = [0.5]\nairspeed_mps = [52.0]\n'))
    (case,) = cases_of(spec)
    doc = case_scenario(spec.scenario, case)
    path = tmp_path / "scenario.toml"
    path.write_text(dumps(doc))
    assert tomllib.loads(path.read_text()) == doc
    assert [f["name"] for f in doc["fault"]] == ["SIM_ACT_DELAY", "SIM_AIL_LOSS"]
    assert [f["value"] for f in doc["fault"]] == [0.03, 0.5]
    assert doc["command"][0]["airspeed_mps"] == 52.0
    scn = load_scenario(path)
    assert scn.airspeed_mps == 52.0 and scn.law == "nominal"


def test_any_plant_parameter_is_an_axis_set_at_the_start(tmp_path: Path) -> None:
    """``SIM_GYR_NOISE = [0.0, 0.02]`` (a parameter no named axis sets): each case's scenario
    sets it at t = 0 before the base's fault, cases.csv has its column, and the noise reaches
    the plant: the flight with it tracks differently from the one without."""
    spec = write_spec(tmp_path, 'law = ["ir_mrac"]\nSIM_GYR_NOISE = [0.0, 0.02]\n')
    loaded = load_spec(spec)
    assert loaded.axes == ("SIM_GYR_NOISE",)
    cases = cases_of(loaded)
    assert [c.value("SIM_GYR_NOISE") for c in cases] == [0.0, 0.02]
    result = run_campaign(spec, tmp_path / "out", workers=1, echo=False, plots=False)
    assert [r["status"] for r in result.rows] == ["ok", "ok"]
    assert [r["SIM_GYR_NOISE"] for r in result.rows] == ["0.0", "0.02"]
    for case in cases:
        faults = tomllib.loads((tmp_path / "out" / case.case_id / "scenario.toml").read_text())[
            "fault"]
        assert faults[0] == {"t_s": 0.0, "name": "SIM_GYR_NOISE",
                             "value": case.value("SIM_GYR_NOISE")}
        assert faults[1]["name"] == "SIM_AIL_LOSS"  # the base scenario's fault, kept
    quiet, noisy = (float(r["bank_rms_before_deg"]) for r in result.rows)
    assert quiet != noisy


def test_plant_parameter_axes_leave_the_named_axes_cases_as_they_were(tmp_path: Path) -> None:
    """Adding a plant-parameter axis keeps the named axes' order and draws: the draws of
    ``act_delay_s`` are the same with and without ``SIM_GYR_NOISE`` beside it."""
    base = write_spec(tmp_path / "a", 'law = ["nominal"]\n')
    base.write_text(base.read_text() + "[sample]\ncount = 3\nact_delay_s = [0.0, 0.1]\n")
    more = write_spec(tmp_path / "b", 'law = ["nominal"]\nSIM_GYR_NOISE = [0.01]\n')
    more.write_text(more.read_text() + "[sample]\ncount = 3\nact_delay_s = [0.0, 0.1]\n")
    a, b = cases_of(load_spec(base)), cases_of(load_spec(more))
    assert [c.value("act_delay_s") for c in a] == [c.value("act_delay_s") for c in b]
    assert [c.values[:1] for c in b] == [c.values for c in a]  # named axes first


def test_margin_flies_every_flight_with_the_plant_parameters(tmp_path: Path) -> None:
    """The generic path behind ``--link-latency-ms``: a parameter fixed in every flight of the
    search (one batch: lo and hi), in cases.csv, each flight's scenario and margin.json."""
    from mission.margin import find_margins

    report = find_margins("c172p", ["nominal"], tmp_path, hi=0.3, tol_s=0.5, duration_s=11.0,
                          workers=1, echo=False, plant_parameters={"SIM_GYR_NOISE": 0.001})
    assert report["plant_parameters"] == {"SIM_GYR_NOISE": 0.001}
    with (tmp_path / "cases.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    assert [(r["act_delay_s"], r["SIM_GYR_NOISE"]) for r in rows] == [("0.0", "0.001"),
                                                                       ("0.3", "0.001")]
    for r in rows:
        faults = tomllib.loads((tmp_path / r["case_id"] / "scenario.toml").read_text())["fault"]
        assert {"t_s": 0.0, "name": "SIM_GYR_NOISE", "value": 0.001} in faults
    with pytest.raises(ConfigError, match="SIM_ACT_DELAY"):
        find_margins("c172p", ["nominal"], tmp_path / "x",
                     plant_parameters={"SIM_ACT_DELAY": 0.1})


def _margin_cli(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, list[str]]:
    from mission.margin import add_margin_parser

    p = argparse.ArgumentParser()
    add_margin_parser(p.add_subparsers())
    args = p.parse_args(argv)
    return args.func(args), capsys.readouterr().err.strip().splitlines()


def test_link_latency_is_set_in_every_margin_flight(tmp_path: Path, capsys) -> None:
    code, lines = _margin_cli(["margin", "--law", "nominal", "--link-latency-ms", "20",
                               "--hi", "0.3", "--tol-s", "0.5", "--duration-s", "11",
                               "--workers", "1", "--out", str(tmp_path)], capsys)
    assert code == 0, lines
    with (tmp_path / "cases.csv").open(newline="") as f:
        assert {r["SIM_LINK_LAT_MS"] for r in csv.DictReader(f)} == {"20.0"}
    report = json.loads((tmp_path / "margin.json").read_text())
    assert report["plant_parameters"] == {"SIM_LINK_LAT_MS": 20.0}


WARM_WORKER = textwrap.dedent("""
    import sys
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context
    from pathlib import Path

    import numba

    def compiled():
        return sum(1 for m in list(sys.modules.values())
                   if getattr(m, "__name__", "").startswith("companion.control.kernels")
                   for f in vars(m).values()
                   if isinstance(f, numba.core.registry.CPUDispatcher) and f.signatures)

    def in_worker():
        return "plant_bridge.jsbsim_aircraft" in sys.modules, compiled()

    if __name__ == "__main__":
        if sys.argv[1] == "warm":
            from mission.campaign.executors import warm_up
            warm_up(Path(sys.argv[2]), ["nominal", "ir_mrac", "nominal"])
        with ProcessPoolExecutor(1, mp_context=get_context("fork")) as pool:
            print(*pool.submit(in_worker).result())
""")


def test_warm_up_gives_forked_workers_the_modules_and_kernels(tmp_path: Path) -> None:
    """A worker forked after ``warm_up`` has the flight's modules and the laws' compiled
    kernels before its first case (without it, neither)."""
    script = tmp_path / "warm.py"
    script.write_text(WARM_WORKER)
    base = ROOT / "mission" / "scenarios" / "short.toml"
    seen = {}
    for mode in ("cold", "warm"):
        out = subprocess.run([sys.executable, str(script), mode, str(base)], cwd=ROOT,
                             capture_output=True, text=True, timeout=300, check=True)
        imported, kernels = out.stdout.split()
        seen[mode] = (imported == "True", int(kernels))
    assert seen["cold"] == (False, 0)
    assert seen["warm"][0] and seen["warm"][1] >= 3


@pytest.mark.parametrize("spec", sorted((Path(__file__).parents[2] / "mission" / "campaigns")
                                        .glob("*.toml")), ids=lambda p: p.stem)
def test_every_shipped_campaign_loads_and_names_its_cases(spec: Path) -> None:
    cases = cases_of(load_spec(spec))
    assert cases and len({c.case_id for c in cases}) == len(cases)


def test_a_spec_named_as_its_scenario_flies_the_scenario_not_itself(tmp_path: Path) -> None:
    spec = tmp_path / "short.toml"
    spec.write_text('name = "s"\nscenario = "short.toml"\nmetrics = ["bank_rms_after_deg"]\n'
                    '[sweep]\nlaw = ["nominal"]\n')
    assert load_spec(spec).scenario.parent.name == "scenarios"
