"""A hostile-input corpus: config values, YAML, --set, files, saved plans, manifests, resources.

Every case must give exit 2 and exactly one line on stderr naming the key or file, no
traceback, within a few seconds and 500 MB, and leave every file that was there before
byte-identical (and nothing new). Most run in-process through `cli.main` (fast); a sample
runs as a subprocess under an address-space limit, its peak RSS measured by wait4.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import resource
import shutil
import subprocess
import sys
import time
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import PAPER
from wsnsim.cli import main
from wsnsim.plan import load_plan

RELEASE_ARRAYS = ("trajectory_m", "x", "blocks", "rate_bps_hz", "theta_history_j", "eta_history",
                  "eta_outer")  # fmt: skip
BASE = ["--set", "planner.schemes=[static]", "--set", "mission.duration_s=40"]
MAX_S = 10.0  # in-process wall time per case; typically < 1 s (generous: CI machines are shared)
MAX_RSS_GROWTH_KB = 500 * 1024


@dataclass
class Case:
    id: str
    argv: Callable[[Path], list[str]]  # sandbox -> arguments of `wsnsim`
    names: str  # what the error line must contain (the key or the file)
    prepare: Callable[[Path], None] = field(default=lambda d: None)
    cwd: str | None = None  # sub-folder of the sandbox to run in


def _plan_cmd(*sets: str, config: str = "paper.yaml") -> Callable[[Path], list[str]]:
    def argv(d: Path) -> list[str]:
        extra = [a for s in sets for a in ("--set", s)]
        return ["plan", str(d / config), "--out", str(d / "out"), *BASE, *extra]

    return argv


def _run_cmd(*sets: str) -> Callable[[Path], list[str]]:
    def argv(d: Path) -> list[str]:
        extra = [a for s in sets for a in ("--set", s)]
        return ["run", str(d / "paper.yaml"), "--out", str(d / "out"), *BASE, *extra]

    return argv


def _sim_cmd(plans: str = "plans", *sets: str) -> Callable[[Path], list[str]]:
    def argv(d: Path) -> list[str]:
        extra = [a for s in sets for a in ("--set", s)]
        return ["simulate", str(d / "paper.yaml"), "--plan", str(d / plans), "--out",
                str(d / "out"), *BASE, *extra]  # fmt: skip

    return argv


def _simulate_into(d: Path, out: Path) -> list[str]:
    return ["simulate", str(d / "paper.yaml"), "--plan", str(d / "plans"), "--out", str(out), *BASE]


def _write(name: str, content: bytes | str) -> Callable[[Path], None]:
    def prepare(d: Path) -> None:
        path = d / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, str):
            path.write_text(content)
        else:
            path.write_bytes(content)

    return prepare


def _yaml_case(id: str, content: bytes | str, names: str = "bad.yaml") -> Case:
    return Case(id, _plan_cmd(config="bad.yaml"), names, _write("bad.yaml", content))


def _rewrite_plan(change: Callable[[dict, dict], None]) -> Callable[[Path], None]:
    """Edit plans/static/plan.npz: change(meta, arrays) mutates the dicts in place; written in
    the release's layout (every array dense, as read by every later one)."""

    def prepare(d: Path) -> None:
        path = d / "plans" / "static" / "plan.npz"
        plan = load_plan(path)
        with np.load(path) as z:
            meta = json.loads(str(z["meta"]))
        arrays = {k: getattr(plan, k) for k in RELEASE_ARRAYS}
        change(meta, arrays)
        with path.open("wb") as fh:
            np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)

    return prepare


def _set_array(name: str, edit: Callable[[np.ndarray], np.ndarray]) -> Callable[[Path], None]:
    return _rewrite_plan(lambda meta, arrays: arrays.__setitem__(name, edit(arrays[name])))


def _set_meta(key: str, value: object) -> Callable[[Path], None]:
    return _rewrite_plan(lambda meta, arrays: meta.__setitem__(key, value))


def _negative_block(b: np.ndarray) -> np.ndarray:
    b = b.copy()
    b[0, 0] = -3
    return b


def _nan_rate(r: np.ndarray) -> np.ndarray:
    r = r.copy()
    r[1, 2] = np.nan
    return r


def _too_many_blocks(b: np.ndarray) -> np.ndarray:
    b = b.copy()
    b[:, 0] = 100
    return b


def _moved_layout(meta: dict, arrays: dict) -> None:
    meta["config"]["sensors"]["positions_m"][0] = [-650.0, 400.0]


def _terabytes(d: Path) -> None:
    """A hand-made npz whose x.npy header claims a 10^6 x 10^6 array (8 TB)."""
    path = d / "plans" / "static" / "plan.npz"
    with zipfile.ZipFile(path) as z:
        members = {n: z.read(n) for n in z.namelist()}
    buf = io.BytesIO()
    header = {"descr": "<f8", "fortran_order": False, "shape": (10**6, 10**6)}
    np.lib.format.write_array_header_2_0(buf, header)
    members["x.npy"] = buf.getvalue() + b"\0" * 64
    with zipfile.ZipFile(path, "w") as z:
        for name, data in members.items():
            z.writestr(name, data)


def _extra_member(d: Path) -> None:
    with zipfile.ZipFile(d / "plans" / "static" / "plan.npz", "a") as z:
        z.writestr("payload.npy", b"\x93NUMPY")


def _truncate(d: Path) -> None:
    path = d / "plans" / "static" / "plan.npz"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _bomb(levels: int = 9) -> str:
    lines = ['a0: &a0 ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]']
    for i in range(1, levels):
        lines.append(f"a{i}: &a{i} [" + ",".join([f"*a{i - 1}"] * 9) + "]")
    lines.append(f"sensors: {{positions_m: *a{levels - 1}}}")
    return "\n".join(lines) + "\n"


def _paper_text() -> str:
    return PAPER.read_text()


def _run_folder(d: Path) -> None:
    """A folder written by another command (`run`) with a manifest listing its files."""
    out = d / "out"
    out.mkdir()
    (out / "summary.csv").write_text("scheme\nstatic\n")
    (out / "manifest.json").write_text(
        json.dumps({"command": "run", "config": {}, "files": ["summary.csv"]})
    )


def _thesis(d: Path) -> None:
    (d / "out").mkdir()
    (d / "out" / "thesis.tex").write_text("years of work")


def _broken_manifest_out(d: Path) -> None:
    (d / "out").mkdir()
    (d / "out" / "manifest.json").write_text("{not json")
    (d / "out" / "data.csv").write_text("x\n1\n")


HUGE_LIST = "[" + ",".join(["[1, 2]"] * 20_000) + "]"

CASES: list[Case] = [
    # ---------------------------------------------------------------- config values (--set)
    Case("altitude-nan", _plan_cmd("uav.altitude_m=.nan"), "uav.altitude_m"),
    Case("altitude-inf", _plan_cmd("uav.altitude_m=.inf"), "uav.altitude_m"),
    Case("altitude-minus-inf", _plan_cmd("uav.altitude_m=-.inf"), "uav.altitude_m"),
    Case("altitude-1e308", _plan_cmd("uav.altitude_m=1e308"), "uav.altitude_m"),
    Case("altitude-bool", _plan_cmd("uav.altitude_m=true"), "uav.altitude_m"),
    Case("altitude-string-nan", _plan_cmd("uav.altitude_m='nan'"), "uav.altitude_m"),
    Case("speed-bool", _plan_cmd("uav.max_speed_mps=false"), "uav.max_speed_mps"),
    Case("start-nan", _plan_cmd("uav.start_m=[.nan, 0]"), "uav.start_m"),
    Case("end-huge", _plan_cmd("uav.end_m=[1e300, 0]"), "uav.end_m"),
    Case("start-three", _plan_cmd("uav.start_m=[1, 2, 3]"), "uav.start_m"),
    Case("ref-gain-nan", _plan_cmd("link.ref_gain_db=.nan"), "link.ref_gain_db"),
    Case("noise-inf", _plan_cmd("link.noise_dbm=.inf"), "link.noise_dbm"),
    Case("snr-gap-huge-db", _plan_cmd("link.snr_gap_db=1e9"), "link.snr_gap_db"),
    Case("k-factor-inf", _plan_cmd("link.fading.k_factor=.inf"), "link.fading.k_factor"),
    Case("k-factor-nan", _plan_cmd("link.fading.k_factor=.nan"), "link.fading.k_factor"),
    Case("nakagami-m-nan", _plan_cmd("link.fading={model: nakagami, m: .nan}"), "link.fading.m"),
    Case("outage-nan", _plan_cmd("link.outage_target=.nan"), "link.outage_target"),
    Case("bandwidth-bool", _plan_cmd("link.bandwidth_hz=true"), "link.bandwidth_hz"),
    Case("exponent-inf", _plan_cmd("link.pathloss_exponent=.inf"), "link.pathloss_exponent"),
    Case("data-nan", _plan_cmd("sensors.data_bits=.nan"), "sensors.data_bits"),
    Case("data-list-inf", _plan_cmd("sensors.data_bits=[1e6, .inf, 1e6, 1e6]"), "sensors.data_bits"),
    Case("power-negative", _plan_cmd("sensors.tx_power_w=-0.1"), "sensors.tx_power_w"),
    Case("power-bool-list", _plan_cmd("sensors.tx_power_w=[true, 1, 1, 1]"), "sensors.tx_power_w"),
    Case("position-nan", _plan_cmd("sensors.positions_m=[[0, .nan]]"), "sensors.positions_m"),
    Case("position-bool", _plan_cmd("sensors.positions_m=[[true, 0]]"), "sensors.positions_m"),
    Case("positions-empty", _plan_cmd("sensors.positions_m=[]"), "sensors.positions_m"),
    Case("positions-huge-line", _plan_cmd(f"sensors.positions_m={HUGE_LIST}"), "sensors.positions_m"),
    Case("count-zero", _plan_cmd("sensors.random={count: 0}"), "sensors.random.count"),
    Case("count-bool", _plan_cmd("sensors.random={count: true}"), "sensors.random.count"),
    Case("layout-seed-negative", _plan_cmd("sensors.random={count: 4, seed: -1}"), "sensors.random.seed"),
    Case("side-nan", _plan_cmd("sensors.random={count: 4, side_m: .nan}"), "sensors.random.side_m"),
    Case("seed-negative", _plan_cmd("seed=-5"), "seed"),
    Case("seed-float", _plan_cmd("seed=1.5"), "seed"),
    Case("seed-bool", _plan_cmd("seed=true"), "seed"),
    Case("seed-huge", _plan_cmd("seed=1e400"), "seed"),
    Case("slot-zero", _plan_cmd("mission.slot_s=0"), "mission.slot_s"),
    Case("slot-nan", _plan_cmd("mission.slot_s=.nan"), "mission.slot_s"),
    Case("duration-inf", _plan_cmd("mission.duration_s=.inf"), "mission.duration_s"),
    Case("blocks-float", _plan_cmd("mission.blocks_per_slot=10.5"), "mission.blocks_per_slot"),
    Case("capacity-nan", _plan_cmd("battery.capacity_j=.nan"), "battery.capacity_j"),
    Case("capacity-1e300", _plan_cmd("battery.capacity_j=1e300"), "battery.capacity_j"),
    Case("battery-kind-unknown", _plan_cmd("battery.kind=lead"), "battery: needs kind: one of"),
    Case("battery-bare-string", _plan_cmd("battery=peukert"), "battery: needs kind: one of"),
    Case("battery-colon-trap", _plan_cmd("battery={kind:peukert}"), "no space after the colon"),
    Case("fading-colon-trap", _plan_cmd("link.fading={model:rayleigh}"), "link.fading: needs model"),
    Case("fading-bare-string", _plan_cmd("link.fading=rayleigh"), "link.fading: needs model"),
    Case("fading-unknown", _plan_cmd("link.fading.model=weibull"), "link.fading: needs model"),
    Case("traffic-bare-string", _plan_cmd("traffic=poisson"), "traffic: needs model"),
    Case("traffic-colon-trap", _plan_cmd("traffic={model:poisson}"), "traffic: needs model"),
    Case("sim-fading-string", _plan_cmd("simulation.fading=rayleigh"), "simulation.fading"),
    Case("period-nan", _plan_cmd("simulation.period_s=.nan"), "simulation.period_s"),
    Case("radio-custom-only", _plan_cmd("radio={profile: paper, sleep_power_w: 1e-3}"), "sleep_power_w"),
    Case("tolerance-nan", _plan_cmd("planner.tolerance=.nan"), "planner.tolerance"),
    Case("schemes-empty", _plan_cmd("planner.schemes=[]"), "planner.schemes"),
    Case("schemes-repeat", _plan_cmd("planner.schemes=[static, static]"), "planner.schemes"),
    Case("unknown-key", _plan_cmd("uav.wings=2"), "uav.wings"),
    Case("colon-trap-key", _plan_cmd("uav={altitude_m:100}"), "uav.altitude_m:100"),
    Case("section-is-value", _plan_cmd("uav=5"), "uav"),
    # ---------------------------------------------------------------- resources
    Case("slots-1e7", _plan_cmd("mission.duration_s=5e6", "simulation.period_s=1e7"), "mission.duration_s / mission.slot_s"),
    Case("blocks-1e12", _plan_cmd("mission.blocks_per_slot=1e12"), "mission.blocks_per_slot"),
    Case("slot-blocks", _run_cmd("mission.blocks_per_slot=100000", "mission.duration_s=100"), "blocks_per_slot"),
    Case("slot-tiny", _plan_cmd("mission.slot_s=1e-9"), "mission.duration_s / mission.slot_s"),
    Case("nodes-1e5", _plan_cmd("sensors.random={count: 100000}"), "sensors.random.count"),
    Case("missions-1e7", _plan_cmd("simulation.missions=1e7"), "simulation.missions"),
    Case("sim-duration-huge", _run_cmd("simulation.duration_s=1e14"), "simulation"),
    Case("period-over-slot", _run_cmd("simulation.period_s=1e12"), "simulation.period_s / mission.slot_s"),
    Case("until-never-ends", _run_cmd("simulation.missions=null", "simulation.until=first_dead", "battery.capacity_j=1e12"), "simulation.until"),
    Case("iterations-1e9", _plan_cmd("planner.max_outer_iterations=1e9"), "planner.max_outer_iterations"),
    Case("replicates-1e8", _plan_cmd("sweep.replicates=1e8"), "sweep.replicates"),
    Case("range-num-1e7", _plan_cmd("sweep.axes={seed: {start: 0, stop: 1, num: 10000000}}"), "sweep.axes.seed.num"),
    Case("cells-1e6", _plan_cmd("sweep.axes={seed: {start: 0, stop: 999, num: 1000}, mission.duration_s: {start: 40, stop: 1039, num: 1000}}"), "sweep"),
    # ---------------------------------------------------------------- YAML files
    _yaml_case("alias-bomb", _bomb()),
    _yaml_case("recursive-alias", "sensors: &s {positions_m: [*s]}\n"),
    _yaml_case("duplicate-top", _paper_text() + "\nseed: 7\n"),
    _yaml_case("duplicate-nested", "uav: {altitude_m: 100, altitude_m: 200}\n" + _paper_text().replace("uav:", "uav_:")),
    _yaml_case("non-utf8", _paper_text().encode() + b"\n# caf\xe9\n"),
    _yaml_case("utf16", _paper_text().encode("utf-16")),
    _yaml_case("ten-megabytes", "# " + "x" * (10 << 20) + "\n"),
    _yaml_case("deep-nesting", "a: " + "[" * 5000 + "]" * 5000 + "\n"),
    _yaml_case("top-level-list", "- 1\n- 2\n"),
    _yaml_case("empty-file", ""),
    _yaml_case("syntax-error", "sensors: {positions_m: [[0, 0]\nuav: ]\n"),
    _yaml_case("random-bytes", np.random.default_rng(1).bytes(4096)),
    _yaml_case("python-tag", "seed: !!python/object/apply:os.system ['echo hi']\n"),
    _yaml_case("unhashable-key", "? [a, b]\n: 1\n"),
    _yaml_case("nul-bytes", "seed: 1\0\0\n"),
    Case("config-is-folder", lambda d: ["plan", str(d / "plans"), "--out", str(d / "out")], "plans"),
    Case("config-missing", lambda d: ["plan", str(d / "nope.yaml"), "--out", str(d / "out")], "nope.yaml"),
    # ---------------------------------------------------------------- --set syntax
    Case("set-no-equals", _plan_cmd("seed"), "--set 'seed'"),
    Case("set-no-key", _plan_cmd("=5"), "--set '=5'"),
    Case("set-bad-yaml", _plan_cmd("uav.altitude_m=[unclosed"), "--set uav.altitude_m"),
    Case("set-value-not-section", _plan_cmd("uav.altitude_m.x=1"), "uav.altitude_m.x"),
    Case("set-alias-bomb", _plan_cmd("sensors.positions_m=" + " ".join(_bomb(8).split("\n")[:1])), "sensors.positions_m"),
    Case("set-recursive", _plan_cmd("sensors.data_bits=&x [*x]"), "--set sensors.data_bits"),
    Case("set-duplicate", _plan_cmd("uav={altitude_m: 1, altitude_m: 2}"), "duplicate key"),
    # ---------------------------------------------------------------- output folders
    Case("out-dot", lambda d: ["plan", str(d / "paper.yaml"), "--out", ".", *BASE], "--out .", cwd="plans"),
    Case("out-parent-of-cwd", lambda d: ["plan", str(d / "paper.yaml"), "--out", "..", *BASE], "--out ..", cwd="plans"),
    Case("out-is-file", lambda d: ["plan", str(d / "paper.yaml"), "--out", str(d / "paper.yaml"), *BASE], "paper.yaml"),
    Case("out-under-file", lambda d: ["plan", str(d / "paper.yaml"), "--out", str(d / "paper.yaml" / "o"), *BASE], "paper.yaml"),
    Case("out-not-wsnsim", _plan_cmd(), "was not written by wsnsim", _thesis),
    Case("out-broken-manifest-force", lambda d: [*_plan_cmd()(d), "--force"], "--out", _broken_manifest_out),
    Case("out-other-command", _plan_cmd(), "holds the results of `wsnsim run`", _run_folder),
    Case("out-other-command-force", lambda d: [*_plan_cmd()(d), "--force"], "wsnsim run", _run_folder),
    Case("out-is-plan-input", lambda d: _simulate_into(d, d / "plans"), "input"),
    Case("out-inside-plan-input", lambda d: _simulate_into(d, d / "plans" / "x"), "input"),
    Case("workers-zero", lambda d: ["sweep", str(d / "paper.yaml"), "--out", str(d / "out"), *BASE, "--set", "sweep.axes={seed: [1, 2]}", "--workers", "0"], "--workers"),
    Case("workers-not-int", lambda d: ["sweep", str(d / "paper.yaml"), "--out", str(d / "out"), "--workers", "two"], "--workers"),
    # ---------------------------------------------------------------- saved plans
    Case("plan-truncated", _sim_cmd(), "plan.npz", _truncate),
    Case("plan-random-bytes", _sim_cmd(), "plan.npz", _write("plans/static/plan.npz", np.random.default_rng(2).bytes(5000))),
    Case("plan-empty", _sim_cmd(), "plan.npz", _write("plans/static/plan.npz", b"")),
    Case("plan-negative-blocks", _sim_cmd(), "plan.npz", _set_array("blocks", _negative_block)),
    Case("plan-too-many-blocks", _sim_cmd(), "plan.npz", _set_array("blocks", _too_many_blocks)),
    Case("plan-float-blocks", _sim_cmd(), "plan.npz", _set_array("blocks", lambda b: b + 0.5)),
    Case("plan-nan-rates", _sim_cmd(), "plan.npz", _set_array("rate_bps_hz", _nan_rate)),
    Case("plan-negative-rates", _sim_cmd(), "plan.npz", _set_array("rate_bps_hz", lambda r: -r)),
    Case("plan-scaled-rates", _sim_cmd(), "plan.npz", _set_array("rate_bps_hz", lambda r: 2 * r)),
    Case("plan-wrong-shape", _sim_cmd(), "plan.npz", _set_array("x", lambda x: x[:, :10])),
    Case("plan-trajectory-inf", _sim_cmd(), "plan.npz", _set_array("trajectory_m", lambda q: np.full_like(q, np.inf))),
    Case("plan-hand-moved-layout", _sim_cmd(), "plan.npz", _rewrite_plan(_moved_layout)),
    Case("plan-other-layout", _sim_cmd("plans_other"), "another scenario"),
    Case("plan-other-mission", _sim_cmd("plans", "mission.duration_s=50"), "another scenario"),
    Case("plan-terabyte-header", _sim_cmd(), "plan.npz", _terabytes),
    Case("plan-extra-member", _sim_cmd(), "plan.npz", _extra_member),
    Case("plan-meta-missing-field", _sim_cmd(), "plan.npz", _rewrite_plan(lambda m, a: m.pop("theta_j"))),
    Case("plan-meta-bad-type", _sim_cmd(), "plan.npz", _set_meta("feasible", "yes")),
    Case("plan-meta-nan-theta", _sim_cmd(), "plan.npz", _set_meta("theta_block_j", float("nan"))),
    Case("plan-meta-edited-theta", _sim_cmd(), "plan.npz", _set_meta("theta_block_j", 0.001)),
    Case("plan-meta-bad-scheme", _sim_cmd(), "plan.npz", _set_meta("scheme", "teleport")),
    Case("plan-meta-bad-config", _sim_cmd(), "plan.npz", _rewrite_plan(lambda m, a: m["config"]["uav"].update(altitude_m=-1))),
    Case("plan-folder-missing", _sim_cmd("nope"), "nope"),
    Case("plan-folder-empty", _sim_cmd("empty"), "empty", lambda d: (d / "empty").mkdir()),
    # ---------------------------------------------------------------- manifests, summaries
    Case("plan-broken-manifest", _sim_cmd(), "manifest.json", _write("plans/manifest.json", "{oops")),
    Case("plan-manifest-not-dict", _sim_cmd(), "manifest.json", _write("plans/manifest.json", "[1, 2]")),
    Case("summary-binary", _sim_cmd(), "plan_summary.csv", _write("plans/plan_summary.csv", b"\xff\xfe\x00garbage\x00")),
    Case("summary-no-scheme", _sim_cmd(), "plan_summary.csv", _write("plans/plan_summary.csv", "a,b\n1,2\n")),
    Case("summary-other-schemes", _sim_cmd(), "plan_summary.csv", _write("plans/plan_summary.csv", "scheme\noptimized\n")),
    Case("report-broken-manifest", lambda d: ["report", str(d / "rep")], "rep", _write("rep/manifest.json", "{oops")),
    Case("report-broken-parquet", lambda d: ["report", str(d / "plans")], "plans", _write("plans/rounds.parquet", "not parquet")),
]  # fmt: skip


@pytest.fixture(scope="module")
def template(tmp_path_factory) -> Path:
    """paper.yaml, a valid plan folder, and plans for another layout with as many nodes."""
    d = tmp_path_factory.mktemp("hostile")
    shutil.copy(PAPER, d / "paper.yaml")
    assert main(["plan", str(d / "paper.yaml"), "--out", str(d / "plans"), *BASE, "-q"]) == 0
    other = "sensors.positions_m=[[-600, 400], [-300, -500], [200, 500], [650, -400]]"
    args = ["plan", str(d / "paper.yaml"), "--out", str(d / "plans_other"), *BASE, "--set", other]
    assert main([*args, "-q"]) == 0
    return d


def _snapshot(root: Path) -> dict[str, str | None]:
    """Every path under root: sha256 of files, None for folders."""
    return {
        p.relative_to(root).as_posix(): (
            hashlib.sha256(p.read_bytes()).hexdigest() if p.is_file() else None
        )
        for p in sorted(root.rglob("*"))
    }


def _sandbox(template: Path, tmp_path: Path, case: Case) -> Path:
    d = tmp_path / "s"
    shutil.copytree(template, d)
    case.prepare(d)
    return d


def test_corpus_size() -> None:
    assert len(CASES) >= 80
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_hostile_input(case: Case, template, tmp_path, capsys, monkeypatch) -> None:
    d = _sandbox(template, tmp_path, case)
    if case.cwd:
        monkeypatch.chdir(d / case.cwd)
    before = _snapshot(d)
    capsys.readouterr()
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    code = main(case.argv(d))
    elapsed = time.perf_counter() - t0
    rss_growth = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0
    captured = capsys.readouterr()
    err = captured.err
    assert code == 2, err
    assert err.count("\n") == 1 and err.endswith("\n"), err
    assert err.startswith("wsnsim: error: ") and "Traceback" not in err
    assert case.names in err, err
    assert len(err) < 400
    assert captured.out == ""
    assert elapsed < MAX_S, f"{elapsed:.1f} s"
    assert rss_growth < MAX_RSS_GROWTH_KB
    assert _snapshot(d) == before  # byte-identical, nothing new


SUBPROCESS_SAMPLE = [
    "slots-1e7",
    "blocks-1e12",
    "replicates-1e8",
    "range-num-1e7",
    "alias-bomb",
    "ten-megabytes",
    "plan-terabyte-header",
    "until-never-ends",
]


@pytest.mark.slow
@pytest.mark.parametrize("case_id", SUBPROCESS_SAMPLE)
def test_hostile_input_subprocess(case_id: str, template, tmp_path) -> None:
    """As the console script, under a 2 GB address-space limit; peak RSS under 500 MB."""
    case = next(c for c in CASES if c.id == case_id)
    d = _sandbox(template, tmp_path, case)
    before = _snapshot(d)
    limit = 2 << 30

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    env = os.environ | {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    cmd = [sys.executable, "-m", "wsnsim.cli", *case.argv(d)]
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, preexec_fn=cap, env=env
    )
    out, err = proc.stdout.read(), proc.stderr.read().decode()
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    elapsed = time.perf_counter() - t0
    assert proc.returncode == 2, err
    assert err.count("\n") == 1 and "Traceback" not in err and case.names in err, err
    assert out == b""
    assert usage.ru_maxrss < 500 * 1024, f"{usage.ru_maxrss / 1024:.0f} MB"
    assert elapsed < 30  # Python start-up and imports included, on a loaded machine
    assert _snapshot(d) == before
