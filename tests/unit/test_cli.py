"""The command line: exit codes, one-line errors, nothing half-written."""

from __future__ import annotations

import re
import signal
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

from tests.conftest import PAPER
from tests.unit.test_config import SIMULATION_ONLY
from wsnsim.cli import main
from wsnsim.plan import load_plan


def test_bad_key_exits_2_with_one_line(tmp_path, capsys) -> None:
    out = tmp_path / "out"
    assert main(["plan", str(PAPER), "--out", str(out), "--set", "uav.wings=2"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == "wsnsim: error: uav.wings: unknown key"
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_missing_config_file_exits_2(tmp_path, capsys) -> None:
    assert main(["plan", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "nope.yaml: cannot read" in capsys.readouterr().err


def test_console_script_runs_as_module(tmp_path) -> None:
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "wsnsim.cli",
            "plan",
            str(PAPER),
            "--out",
            str(tmp_path / "o"),
            "--set",
            "mission.slot_s=-1",
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.count("\n") == 1


@pytest.mark.parametrize("overrides", [o for o, _ in SIMULATION_ONLY])
def test_plan_accepts_what_only_a_simulation_refuses(tmp_path, capsys, overrides) -> None:
    sets = [a for o in [*overrides, "planner.schemes=[static]"] for a in ("--set", o)]
    assert main(["plan", str(PAPER), *sets, "--out", str(tmp_path / "plan"), "-q"]) == 0
    message = dict((tuple(o), m) for o, m in SIMULATION_ONLY)[tuple(overrides)]
    capsys.readouterr()
    for command in (["run"], ["simulate", "--plan", str(tmp_path / "plan")]):
        out = tmp_path / command[0]
        assert main([command[0], str(PAPER), *command[1:], *sets, "--out", str(out)]) == 2
        assert capsys.readouterr().err == f"wsnsim: error: {message}\n"
        assert not out.exists()


def test_plan_writes_tables_figures_and_plans(tmp_path) -> None:
    out = tmp_path / "run"
    args = ["plan", str(PAPER), "--out", str(out), "--set", "planner.schemes=[straight, static]"]
    assert main(args) == 0
    summary = pd.read_csv(out / "plan_summary.csv")
    assert list(summary.scheme) == ["straight", "static"]
    assert {
        "scheme",
        "feasible",
        "theta_j",
        "lower_bound_j",
        "outer_iterations",
        "solve_s",
        "reason",
    } <= set(summary.columns)
    traj = pd.read_csv(out / "straight" / "trajectory.csv")
    assert list(traj.columns) == ["slot", "time_s", "x_m", "y_m"] and len(traj) == 200
    sched = pd.read_parquet(out / "static" / "schedule.parquet")
    assert list(sched.columns) == ["slot", "node", "x", "blocks", "rate_bps_hz"]
    static = load_plan(out / "static" / "plan.npz")
    scheduled = np.count_nonzero((static.x != 0) | (static.blocks != 0))
    assert 0 < len(sched) == scheduled < 800  # only the scheduled (slot, node) pairs
    assert sched.set_index(["slot", "node"]).index.is_monotonic_increasing
    assert np.array_equal(sched["x"], static.x[sched["node"], sched["slot"]])
    assert np.array_equal(sched["blocks"], static.blocks[sched["node"], sched["slot"]])
    assert (out / "manifest.json").stat().st_size > 0
    assert not list(out.rglob("*.png"))  # figures only on request (--figures, run, report)
    assert main([*args, "--figures"]) == 0
    for name in ("trajectories.png", "straight/schedule.png"):
        assert (out / name).stat().st_size > 0
    plan = load_plan(out / "static" / "plan.npz")
    assert plan.theta_j == summary.set_index("scheme").theta_j["static"]
    # the same config again may replace it; a different config needs --force
    assert main(args) == 0
    assert main([*args, "--set", "seed=1"]) == 2
    assert main([*args, "--set", "seed=1", "--force"]) == 0


def test_infeasible_straight_is_a_row_not_a_crash(tmp_path) -> None:
    out = tmp_path / "run"
    assert (
        main(
            [
                "plan",
                str(PAPER),
                "--out",
                str(out),
                "--set",
                "sensors.data_bits=50e6",
                "--set",
                "planner.schemes=[straight, static]",
            ]
        )
        == 3  # both infeasible: a row each, and the exit code says no scheme is feasible
    )
    summary = pd.read_csv(out / "plan_summary.csv")
    assert not summary.feasible.any()
    assert summary.reason.str.contains("infeasible on the straight").any()


def test_run_simulate_and_report(tmp_path, capsys) -> None:
    base = ["--set", "planner.schemes=[straight, static]", "--set", "simulation.missions=3"]
    run = tmp_path / "run"
    assert main(["run", str(PAPER), "--out", str(run), *base]) == 0
    rounds = pd.read_parquet(run / "rounds.parquet")
    assert set(rounds.scheme) == {"straight", "static"} and rounds["round"].nunique() == 3
    for name in ("plan_summary.csv", "summary.csv", "lifetime.csv", "alive.png", "manifest.json"):
        assert (run / name).is_file()
    # simulate saved plans under another battery: no planning, same plans
    sim = tmp_path / "sim"
    args = ["simulate", str(PAPER), "--out", str(sim), "--plan", str(run), *base]
    assert main([*args, "--set", "battery.capacity_j=1.0"]) == 0
    assert not (sim / "plan_summary.csv").exists()
    assert pd.read_csv(sim / "lifetime.csv").fnd_round.notna().all()
    (run / "alive.png").unlink()
    assert main(["report", str(run)]) == 0
    assert (run / "alive.png").is_file()
    # plans made for another mission are refused with exit 2
    bad = ["simulate", str(PAPER), "--out", str(tmp_path / "bad"), "--plan", str(run)]
    assert main([*bad, "--set", "mission.duration_s=50"]) == 2
    assert "another scenario" in capsys.readouterr().err


def test_sweep_command(tmp_path) -> None:
    out = tmp_path / "sw"
    args = ["sweep", str(PAPER), "--out", str(out), "--set", "planner.schemes=[static]",
            "--set", "sweep.axes={sensors.data_bits: [1.0e6, 2.0e6]}"]  # fmt: skip
    assert main(args) == 0
    table = pd.read_parquet(out / "sweep.parquet")
    assert len(table) == 2 and table.theta_j.iloc[1] == pytest.approx(2 * table.theta_j.iloc[0])
    assert main([*args, "--workers", "0"]) == 2


def test_version(capsys) -> None:
    from wsnsim import __version__

    assert main(["--version"]) == 0
    assert capsys.readouterr().out.startswith(f"wsnsim {__version__} ")


def test_help_has_a_description_examples_and_help_for_every_argument(capsys) -> None:
    from wsnsim.cli import build_parser

    assert main(["--help"]) == 0
    top = capsys.readouterr().out
    assert "thin shell" not in top and "plan and simulate" in top and "examples:" in top
    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert set(commands) == {"plan", "simulate", "run", "sweep", "config", "report", "compare"}
    for name, sub in commands.items():
        assert sub.description and f"wsnsim {name} " in sub.epilog
        for action in sub._actions:
            assert action.help, f"{name} {action.dest} has no help"


def test_bad_arguments_are_one_line(capsys) -> None:
    assert main(["run", "--bogus"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("wsnsim: error:")


def test_progress_lines_when_stderr_is_not_a_terminal(tmp_path) -> None:
    """Piped stderr gets log lines with what is done, the rate and the time left."""
    out = tmp_path / "o"
    args = ["run", str(PAPER), "--out", str(out), "--set", "planner.schemes=[straight]",
            "--set", "simulation.missions=400", "--set", "simulation.until=null"]  # fmt: skip
    env = {**__import__("os").environ, "WSNSIM_PROGRESS_S": "0"}
    r = subprocess.run(
        [sys.executable, "-m", "wsnsim.cli", *args], capture_output=True, text=True, env=env
    )
    assert r.returncode == 0, r.stderr
    lines = [x for x in r.stderr.splitlines() if x.startswith("wsnsim: simulate: ")]
    assert len(lines) > 10
    mid = lines[len(lines) // 2]
    assert re.search(r"simulate: \d+/400 missions \(\d+ %\), [\d.e+]+ mission/s, ~.* left", mid)
    assert "\r" not in r.stderr  # no terminal bar redraws
    # the run ends by saying where each output is
    assert f"outputs in {out}/" in r.stdout
    for name in ("plan_summary.csv", "summary.csv", "lifetime.csv", "rounds.parquet", "plan.npz"):
        assert name in r.stdout
    # like with like: design theta next to the simulated max, not the mean alone
    header = next(x for x in r.stdout.splitlines() if "theta_design_j" in x).split()
    assert header[1:4] == ["theta_design_j", "energy_tx_max_j", "energy_max_j"]


def test_quiet_prints_nothing_and_verbose_logs_steps(tmp_path) -> None:
    base = ["plan", str(PAPER), "--set", "planner.schemes=[straight]"]
    q = subprocess.run(
        [sys.executable, "-m", "wsnsim.cli", *base, "--out", str(tmp_path / "q"), "-q"],
        capture_output=True,
        text=True,
    )
    assert q.returncode == 0 and q.stdout == "" and q.stderr == ""
    v = subprocess.run(
        [sys.executable, "-m", "wsnsim.cli", *base, "--out", str(tmp_path / "v"), "-v"],
        capture_output=True,
        text=True,
    )
    assert v.returncode == 0 and "wsnsim: planned straight in" in v.stderr


def test_progress_log_line_and_rate() -> None:
    """The log line's numbers: a fake clock, 30 of 120 done after 10 s -> 3/s, 30 s left."""
    import io

    from wsnsim import progress

    stream = io.StringIO()
    bar = progress.Progress("simulate", total=120, unit="mission", stream=stream)
    bar.start = 0.0
    bar.done = 30
    assert bar.line(now=10.0) == "simulate: 30/120 missions (25 %), 3 mission/s, ~30 s left"
    open_ended = progress.Progress("sweep", unit="cell", stream=stream)
    open_ended.start, open_ended.done = 0.0, 5
    assert open_ended.line(now=125.0) == "sweep: 5 cells, 0.04 cell/s, 2 min 05 s so far"
    assert stream.getvalue() == ""  # nothing logged before the interval


def test_sigterm_inside_a_simpy_process_keeps_its_signal(capsys) -> None:
    # SimPy re-raises a process's exception as type(e)(*e.args): a SIGTERM that lands in a
    # node process must still exit as 128 + 15 with one line (it once crashed the handler)
    import simpy

    from wsnsim.cli import _interrupted
    from wsnsim.progress import Terminated

    def process(env):
        yield env.timeout(1.0)
        raise Terminated(signal.SIGTERM)

    env = simpy.Environment()
    env.process(process(env))
    with pytest.raises(Terminated) as caught:
        env.run()
    assert _interrupted(caught.value) == 128 + signal.SIGTERM
    assert capsys.readouterr().err == "wsnsim: interrupted (SIGTERM)\n"


def test_sigterm_replaced_by_native_code_is_still_a_sigterm() -> None:
    # matplotlib's Agg renderer turns an exception raised by a signal handler during
    # draw_path into "ValueError: Invalid bounding box"; the run must still end as SIGTERM
    import os

    from wsnsim.progress import Terminated, terminate_like_interrupt

    def native_call() -> None:
        try:
            os.kill(os.getpid(), signal.SIGTERM)  # the handler runs before the next bytecode
            for _ in range(1000):
                pass
        except BaseException:
            raise ValueError("Invalid bounding box") from None

    with pytest.raises(Terminated) as caught, terminate_like_interrupt():
        native_call()
    assert caught.value.signum == signal.SIGTERM
    assert isinstance(caught.value.__cause__, ValueError)
    with pytest.raises(ValueError), terminate_like_interrupt():  # no signal: errors stay
        raise ValueError("Invalid bounding box")
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


# the swallowed exception must not reach the unraisable hook (pytest's turns it into this
# warning; Python's prints "Exception ignored in ... Traceback" on stderr)
@pytest.mark.filterwarnings("error::pytest.PytestUnraisableExceptionWarning")
def test_sigterm_swallowed_by_a_finaliser_is_raised_at_the_next_progress_update() -> None:
    # a signal whose handler runs inside a weakref callback or a __del__ (seen in CI:
    # WeakSet._remove) is swallowed there: the run went on, deaf to further SIGTERMs
    import os

    from wsnsim.progress import Progress, Terminated, terminate_like_interrupt

    class Finaliser:
        def __del__(self) -> None:
            os.kill(os.getpid(), signal.SIGTERM)  # the handler runs before the next bytecode
            for _ in range(1000):
                pass

    bar = Progress("test", total=3)
    with pytest.raises(Terminated) as caught, terminate_like_interrupt():
        Finaliser()  # collected at once: its Terminated is swallowed
        bar.update()
    assert caught.value.signum == signal.SIGTERM
    bar.update()  # the block is left: nothing pending
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_manifest_records_the_full_command_line(tmp_path) -> None:
    import json

    args = ["plan", str(PAPER), "--out", str(tmp_path / "o"), "--set", "planner.schemes=[static]"]
    assert main([*args, "-q"]) == 0
    record = json.loads((tmp_path / "o" / "manifest.json").read_text())
    assert record["command"] == "plan" and record["argv"] == ["wsnsim", *args, "-q"]


@pytest.mark.parametrize("content", ["[1, 2]", '{"config": [1]}', '"text"'])
def test_report_of_a_manifest_that_is_no_record_is_one_line(tmp_path, capsys, content) -> None:
    (tmp_path / "o").mkdir()
    (tmp_path / "o" / "manifest.json").write_text(content)
    assert main(["report", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a wsnsim output folder" in err


def test_an_interrupted_step_never_says_done() -> None:
    import io

    from wsnsim import progress

    for stop in (KeyboardInterrupt, ValueError):
        stream = io.StringIO()
        with pytest.raises(stop), progress.Progress("simulate", 10, "mission", stream) as bar:
            bar.start -= 60.0  # long enough for the closing line
            bar.update()
            raise stop
        assert "done" not in stream.getvalue()
    stream = io.StringIO()
    with progress.Progress("simulate", 10, "mission", stream) as bar:
        bar.start -= 60.0
        bar.update()
    assert "simulate: done, 1 missions" in stream.getvalue()


def test_ctrl_c_during_a_run_does_not_claim_done(tmp_path) -> None:
    import os
    import time

    args = ["run", str(PAPER), "--out", str(tmp_path / "o"), "--set", "planner.schemes=[static]",
            "--set", "simulation.missions=1000000", "--set", "simulation.until=null"]  # fmt: skip
    env = {**os.environ, "WSNSIM_PROGRESS_S": "0.2"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "wsnsim.cli", *args],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    lines = []
    for line in proc.stderr:  # type: ignore[union-attr]
        lines.append(line)
        if line.startswith("wsnsim: simulate: ") and len(lines) > 3:
            break
    time.sleep(0.5)
    proc.send_signal(signal.SIGINT)
    lines += proc.stderr.readlines()  # type: ignore[union-attr]
    assert proc.wait(60) == 130
    assert "".join(lines).endswith("wsnsim: interrupted (SIGINT)\n")
    assert not any("done" in line for line in lines)


def test_run_picks_the_closed_loop_only_for_an_adaptive_plan(monkeypatch) -> None:
    from types import SimpleNamespace

    from wsnsim import pipeline

    calls = []
    monkeypatch.setattr("wsnsim.simulation.simulate", lambda c, p, progress: calls.append("open"))
    monkeypatch.setattr(
        "wsnsim.adaptive.simulate_closed_loop",
        lambda c, p, progress: (calls.append("closed"), {"adaptive": "loop"}),
    )
    plans = [SimpleNamespace(scheme="static")]
    assert pipeline.run(None, plans) == (None, {})  # type: ignore[arg-type]
    plans.append(SimpleNamespace(scheme="adaptive"))
    assert pipeline.run(None, plans)[1] == {"adaptive": "loop"}  # type: ignore[arg-type]
    assert calls == ["open", "closed"]


def test_no_feasible_scheme_exits_3_with_one_line_and_no_empty_figure(tmp_path) -> None:
    out = tmp_path / "run"
    r = subprocess.run(
        [sys.executable, "-m", "wsnsim.cli", "run", str(PAPER), "--out", str(out),
         "--set", "sensors.data_bits=500e6"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 3, r.stderr
    lines = r.stderr.strip().splitlines()
    assert lines[-1].startswith("wsnsim: no scheme is feasible, nothing simulated")
    assert "Warning" not in r.stderr and "NaN" not in r.stdout and "Empty DataFrame" not in r.stdout
    assert "infeasible" in r.stdout  # the design table says it, not NaN
    made = {p.name for p in out.iterdir()}
    assert "plan_summary.csv" in made and not made & {"alive.png", "energy_by_state.png"}
    assert not (pd.read_csv(out / "plan_summary.csv")["feasible"]).any()
    assert main(["simulate", str(PAPER), "--plan", str(out), "--out", str(tmp_path / "s"),
                 "--set", "sensors.data_bits=500e6", "-q"]) == 3  # fmt: skip
