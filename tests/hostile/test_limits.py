"""Limits a hostile user found: work that grows with the packets, values whose numbers
overflow or vanish, layouts no mission can fly, and two small table and radio items.

Each refusal is one line naming the key, exit code 2, before any solver or simulation
runs: fast and in little memory. `wsnsim plan` checks only what planning needs, so it
accepts a config only a simulation cannot do. The CLI runs as the console script, in a
subprocess under an address-space limit (a missing limit then fails fast with exit 1
instead of filling the machine's memory), its peak RSS measured by wait4.
"""

from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import pandas as pd
import pytest

from tests.conftest import PAPER, ROOT

# small missions: one scheme, a 40 s mission, two missions (the paper runs to all dead)
SMALL = ["planner.schemes=[static]", "mission.duration_s=40", "simulation.missions=2",
         "simulation.until=null"]  # fmt: skip
ADDRESS_SPACE = 3 << 30
TIMEOUT_S = 300  # a whole plan or run on a loaded machine; a refusal takes about 1 s
REFUSAL_S = 30  # Python start-up and imports included
REFUSAL_RSS_KB = 500 * 1024


@dataclass
class Result:
    code: int
    err: str
    elapsed_s: float
    rss_kb: int


def wsnsim(command: str, out: Path, *sets: str) -> Result:
    """`python -m wsnsim.cli COMMAND configs/paper.yaml --out OUT --set ...` as a subprocess."""

    def cap() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE, ADDRESS_SPACE))

    env = os.environ | {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
                        "PYTHONPATH": str(ROOT)}  # fmt: skip
    cmd = [sys.executable, "-m", "wsnsim.cli", command, str(PAPER), "--out", str(out), "-q"]
    cmd += [a for s in sets for a in ("--set", s)]
    t0 = time.perf_counter()
    with tempfile.TemporaryFile() as err:
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=err, preexec_fn=cap,
                                env=env, cwd=ROOT)  # fmt: skip
        while True:
            pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - t0 > TIMEOUT_S:
                proc.kill()
                proc.wait()
                pytest.fail(f"wsnsim {command} {' '.join(sets)}: still running after {TIMEOUT_S} s")
            time.sleep(0.05)
        proc.returncode = os.waitstatus_to_exitcode(status)
        err.seek(0)
        text = err.read().decode()
    return Result(proc.returncode, text, time.perf_counter() - t0, usage.ru_maxrss)


def assert_refused(result: Result, key: str) -> None:
    """Exit 2, one line naming `key`, no traceback, fast."""
    assert result.code == 2, result.err
    assert result.err.count("\n") == 1 and result.err.startswith("wsnsim: error: "), result.err
    assert key in result.err and "Traceback" not in result.err, result.err
    assert result.elapsed_s < REFUSAL_S


# --------------------------------------------------------------------------- 1. packets
PACKETS = [
    pytest.param("traffic={model: poisson, rate_hz: 1.0e15}", "traffic.rate_hz", id="rate-1e15"),
    pytest.param("traffic={model: poisson, rate_hz: 1.0e7}", "traffic.rate_hz", id="rate-1e7"),
    pytest.param("traffic={model: poisson, rate_hz: 1.0e4}", "traffic.rate_hz", id="rate-1e4"),
    pytest.param("traffic.packet_bits=1e-300", "traffic.packet_bits", id="packet-1e-300"),
    pytest.param("traffic.packet_bits=0.1", "traffic.packet_bits", id="packet-0.1"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("setting", "key"), PACKETS)
def test_too_many_packets_are_refused_by_simulation_not_by_planning(setting, key, tmp_path):
    for command in ("simulate", "run"):
        result = wsnsim(command, tmp_path / command, *SMALL, setting)
        assert_refused(result, key)
        assert "packets" in result.err and not (tmp_path / command).exists()
    assert wsnsim("plan", tmp_path / "plan", *SMALL, setting).code == 0


def test_the_packet_limit_counts_nodes_and_the_poisson_tail():
    from wsnsim.config import MAX_MISSION_PACKETS, ConfigError, check_simulation, load_config
    from wsnsim.targets import mission_packets

    fixed = load_config(PAPER, ["traffic.packet_bits=8000"])
    assert mission_packets(fixed).tolist() == [1250.0] * 4  # 10 Mbit in 8 kbit packets
    # the most packets a node draws in a mission but for probability 1e-9: mean + ~6 sd
    poisson = load_config(PAPER, ["traffic={model: poisson, rate_hz: 1.0}"])
    assert 3600 + 5 * 60 < mission_packets(poisson)[0] < 3600 + 7 * 60
    # just within and just over the limit: 4 nodes x S_k / packet_bits
    bits = 1e7 / (MAX_MISSION_PACKETS / 4)
    check_simulation(load_config(PAPER, [f"traffic.packet_bits={bits}"]))
    with pytest.raises(ConfigError, match=r"^traffic.packet_bits: 1e\+07 packets in one mission"):
        check_simulation(load_config(PAPER, [f"traffic.packet_bits={bits * 0.999}"]))
    # no delays, no packets in memory; a buffer admits at most what it holds
    check_simulation(load_config(PAPER, ["traffic.packet_bits=0.1", "simulation.delay=false"]))
    check_simulation(load_config(PAPER, ["traffic.packet_bits=0.1", "traffic.buffer_bits=1e5"]))


@pytest.mark.slow
def test_a_run_that_may_never_end_is_planned_but_not_simulated(tmp_path):
    endless = ("simulation.missions=null", "simulation.until=first_dead",
               "battery.capacity_j=1e12", "planner.schemes=[static]", "mission.duration_s=40")  # fmt: skip
    assert_refused(wsnsim("run", tmp_path / "run", *endless), "simulation.until")
    assert wsnsim("plan", tmp_path / "plan", *endless).code == 0


# --------------------------------------------------------------------------- 2. numbers
EXTREMES = [
    pytest.param("uav.altitude_m=1e14", id="altitude-1e14"),
    pytest.param("sensors.tx_power_w=1e-300", id="power-1e-300"),
    pytest.param("link.snr_gap_db=399", id="gap-399"),
    pytest.param("link.pathloss_exponent=50", id="exponent-50"),
    pytest.param("link.outage_target=1e-300", id="outage-1e-300"),
    pytest.param("battery={kind: peukert, exponent: 1e15}", id="peukert-1e15"),
    pytest.param("uav.altitude_m=1e-300", id="altitude-1e-300"),
    pytest.param("sensors.data_bits=1e-300", id="data-1e-300"),
    # each within its own bounds, together an SNR of -181 dB
    pytest.param(
        "link={fading: {model: nakagami, m: 0.5}, outage_target: 1.0e-9, pathloss_exponent: 3.3}",
        id="link-together",
    ),
]


@pytest.mark.slow
@pytest.mark.parametrize("setting", EXTREMES)
def test_extreme_values_give_no_numpy_warning(setting, tmp_path):
    for command in ("plan", "run"):
        result = wsnsim(command, tmp_path / command, *SMALL, setting)
        assert "Warning" not in result.err, result.err
        assert result.code in (0, 2), result.err
        if result.code == 2:
            assert_refused(result, setting.split("=")[0])


@pytest.mark.parametrize(
    ("setting", "message"),
    [
        ("uav.altitude_m=1e-300", "uav.altitude_m: Input should be greater than or equal to 1"),
        ("uav.altitude_m=1e14", "uav.altitude_m: Input should be less than or equal to 100000"),
        ("sensors.data_bits=1e-300", "sensors.data_bits must be at least 1 "),
        ("sensors.tx_power_w=[0.1, 0.1, 1e-300, 0.1]", "sensors.tx_power_w must be at least 1e-09"),
        ("link.snr_gap_db=399", "link.snr_gap_db: Input should be less than or equal to 20"),
        ("link.pathloss_exponent=50", "link.pathloss_exponent: Input should be less than or equal"),
        ("link.outage_target=1e-300", "link.outage_target: Input should be greater than or equal"),
        ("battery={kind: peukert, exponent: 1e15}", "battery.exponent: Input should be less"),
        ("uav.altitude_m=1e5", "give node 0 an SNR of"),  # with alpha = 6 below: -240 dB
    ],
)
def test_extreme_values_are_refused_for_their_cause(setting, message):
    """The paper config as shipped (until all dead): the key at fault, not the endless run."""
    from wsnsim.config import ConfigError, load_config

    extra = ["link.pathloss_exponent=6"] if "1e5" in setting else []
    with pytest.raises(ConfigError) as info:
        load_config(PAPER, [setting, *extra])
    assert message in str(info.value) and "simulation.until" not in str(info.value)


def test_values_at_the_bounds_are_accepted():
    from wsnsim.config import check_simulation, load_config

    for setting in ("uav.altitude_m=1", "uav.altitude_m=1e5", "sensors.data_bits=1",
                    "sensors.tx_power_w=1e-9", "link.snr_gap_db=20", "link.pathloss_exponent=6",
                    "link.outage_target=1e-9", "battery={kind: peukert, exponent: 2}"):  # fmt: skip
        check_simulation(load_config(PAPER, [setting, "simulation.missions=10"]))


# --------------------------------------------------------------------------- 3. geometry
@pytest.mark.slow
def test_a_layout_no_mission_can_fly_is_refused_before_any_solver(tmp_path):
    far = "sensors.positions_m=[[-600, 400], [1.0e14, 0], [200, 500]]"
    result = wsnsim("plan", tmp_path / "plan", *SMALL, far)
    assert_refused(result, "sensors.positions_m")
    assert "node 1 at [1e+14, 0] m is out of reach" in result.err
    assert "mission.duration_s: 4e+12 would reach it" in result.err  # 2e14 m at 50 m/s
    assert result.rss_kb < REFUSAL_RSS_KB


def test_out_of_reach_is_refused_only_when_its_data_cannot_get_through():
    from wsnsim.config import ConfigError, load_config

    # 3 km from both ends at T = 40 s: the UAV stays 2 km away, where 10 Mbit do not fit in
    # the mission, but 100 kbit do, sent from afar
    far = ["sensors.positions_m=[[3000, 0], [0, 100]]", "mission.duration_s=40"]
    with pytest.raises(ConfigError, match=r"stays 2012 m away, too far to send its 1e\+07 bits"):
        load_config(PAPER, far)
    assert load_config(PAPER, [*far, "sensors.data_bits=1e5"]).sensors.count == 2
    # the least T flies over it: 6000 m at 50 m/s in 0.5 s slots, plus the first slot
    with pytest.raises(ConfigError, match=r"mission.duration_s: 120.5 would reach it"):
        load_config(PAPER, far)
    load_config(PAPER, [far[0], "mission.duration_s=120.5", "simulation.period_s=3600"])


# --------------------------------------------------------------------------- 4. small items
@pytest.mark.slow
def test_uav_depleted_missions_is_a_nullable_integer_in_summary_csv(tmp_path):
    # in 40 s straight flight serves 13 Mbit per node, the static collector cannot
    result = wsnsim("run", tmp_path / "run", *SMALL, "planner.schemes=[straight, static]",
                    "sensors.data_bits=1.3e7")  # fmt: skip
    assert result.code == 0, result.err
    summary = pd.read_csv(tmp_path / "run" / "summary.csv", dtype=str, keep_default_na=False)
    assert summary["feasible"].tolist() == ["True", "False"]
    assert summary["uav_depleted_missions"].tolist() == ["0", ""]  # not 0.0 and NaN
