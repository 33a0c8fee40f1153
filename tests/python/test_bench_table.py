"""The benchmark table generator (tools/hexapod_tools/bench.py) on fixed inputs: the rows, their
labels, the builds' key, the accuracy check and its table, the exit code, and --merge."""
import numpy as np
import pytest

from hexapod_tools import bench, mujoco_bench


def row(key, verdict="met", **kw):
    r = {"key": key, "what": f"what {key}", "goal": "≤ 2 µs median", "measured": "1172 [768–1303] (n=7) ns",
         "verdict": verdict, "command": "motion_benchmarks --benchmark_filter=BM_ControllerStep/(10|30|50)$",
         "build": "B1", "when": "2026-12-15 05:00, load 0.50 0.60 0.70"}
    r.update(kw)
    return r


def doc(rows, **kw):
    d = {"command": "tools/hexapod bench", "date": "2026-12-15 05:00", "machine": "a CPU, 2 cores",
         "versions": "gcc 12", "builds": {"B1": "x86-64-v3, GNU 12.2.0, `-O3 -DNDEBUG`", "M": "MuJoCo 4.0.1 wheel"},
         "rows": rows, "sections": [("A section", ["| a | b |", "|---|---|", "| 1 | 2 |"])], "comparison": None,
         "notes": []}
    d.update(kw)
    return d


def table_lines(text):
    start = text.index("| what | goal |")
    return [line for line in text[start:].splitlines() if line.startswith("|")][:20]


def test_rows_render_with_every_column_and_escaped_pipes():
    text = bench.render(doc([row("tick"), row("lcm", verdict="**not met**", build="B1 and M")]))
    lines = table_lines(text)
    assert lines[0] == "| what | goal | measured | verdict | command | build | when |"
    assert lines[1] == "|---|---|---|---|---|---|---|"
    tick = lines[2]
    # The regex's pipes are escaped, so the row has exactly 7 cells.
    assert "BM_ControllerStep/(10\\|30\\|50)$" in tick
    assert len([c for c in tick.replace("\\|", "").split("|")[1:-1]]) == 7
    assert tick.endswith("| B1 | 2026-12-15 05:00, load 0.50 0.60 0.70 |")
    assert "**not met**" in lines[3] and "B1 and M" in lines[3]
    assert "- **B1**: x86-64-v3, GNU 12.2.0, `-O3 -DNDEBUG`" in text
    assert "- **M**: MuJoCo 4.0.1 wheel" in text
    assert "Goals not met: 1: what lcm. `tools/hexapod bench` exits 1." in text
    assert "## A section\n\n| a | b |" in text
    assert "**wall-clock** time" in text


def test_every_goal_met_says_exit_0():
    text = bench.render(doc([row("tick"), row("tick10", verdict="—")]))
    assert "Goals not met: 0. `tools/hexapod bench` exits 0." in text


def test_the_comparison_lists_the_rows_of_both_builds():
    comp = {"name": "native", "left": "x86-64-v3", "right": "native", "rows": {"tick": "999 ns"}}
    text = bench.render(doc([row("tick"), row("rt")], comparison=comp))
    assert "## The default level against native" in text
    assert "| what tick | 1172 [768–1303] (n=7) ns | 999 ns |" in text
    assert "| what rt |" not in text.split("## The default level against native")[1]


def test_exit_code():
    assert bench.exit_code([row("a"), row("b", verdict="—")]) == 0
    assert bench.exit_code([row("a"), row("b", verdict="**not met**")]) == 1
    assert bench.exit_code([row("a")], failed_steps=["rt"]) == 1


def test_merge_keeps_old_rows_and_replaces_the_measured_ones():
    old = [row("tick", measured="old"), row("sim", measured="old"), row("lcm", measured="old")]
    new = [row("sim", measured="new"), row("mujoco", measured="new")]
    merged = bench.merge_rows(old, new)
    assert [(r["key"], r["measured"]) for r in merged] == [("tick", "old"), ("sim", "new"), ("lcm", "old"),
                                                          ("mujoco", "new")]


def test_a_merge_keeps_the_last_comparison_beside_the_figures_it_was_measured_with():
    comp = {"name": "native", "left": "x86-64-v3", "right": "native", "rows": {"tick": "999 ns"}}
    old = doc([row("tick", measured="1172 ns"), row("rt", measured="old rt")], comparison=comp)
    new = doc([row("tick", measured="1500 ns")], comparison=None, preamble=[])
    bench.merge_document(dict(old, preamble=[]), new, "tools/hexapod bench --only tick")
    text = bench.render(new)
    assert "| what tick | ≤ 2 µs median | 1500 ns |" in text.split("## The default level")[0]  # the main table: now
    # The comparison keeps both its columns from its own run, not the new left figure.
    assert "| what tick | 1172 ns | 999 ns |" in text.split("## The default level against native")[1]
    # A merge that measured a comparison replaces the old one.
    fresh = {"name": "native", "left": "x86-64-v3", "right": "native", "rows": {"tick": "888 ns"},
             "left_rows": {"tick": "1500 ns"}, "date": "2026-12-15 09:00"}
    again = doc([row("tick", measured="1500 ns")], comparison=fresh, preamble=[])
    bench.merge_document(dict(old, preamble=[]), again, "tools/hexapod bench --only tick --compare native")
    text = bench.render(again)
    assert "| what tick | 1500 ns | 888 ns |" in text and "- measured: 2026-12-15 09:00 (both columns)" in text


def test_spread_and_labels():
    assert bench.spread([3.0, 1.0, 2.0], "{:.0f}") == "2 [1–3] (n=3)"
    assert bench.spread([5.0]) == "5"
    assert bench.spread([]) == "n/a"
    reps = [{"run_name": "BM_PhysicsStep_WalkingTripod_Cvode/min_time:1.000"}]
    assert bench.min_time_note(reps) == "MinTime 1 s (set in the source)"
    assert bench.min_time_note([{"run_name": "BM_ControllerStep/30"}]).startswith("MinTime 0.5 s")
    assert bench.base_name("BM_PhysicsStep_WalkingTripod_Cvode/min_time:1.000") == "BM_PhysicsStep_WalkingTripod_Cvode"
    assert bench.base_name("BM_ControllerStep/30") == "BM_ControllerStep/30"
    assert "NullSink" in bench.NULL_SINK
    assert "VmHWM" in bench.MEMORY_SAMPLING and "50 ms" in bench.MEMORY_SAMPLING


def seg(speed=0.2, duty=(0.5,) * 6, lags=(0, 180, 0, 180, 0, 180), per_cycle=(1.0,) * 6, cot=0.6):
    return {"forward_speed_m_s": speed, "duty_factor": {"per_leg": list(duty)},
            "phase_lag_deg": {"touchdown": list(lags)}, "touchdowns": {"per_cycle": list(per_cycle)},
            "cost_of_transport": cot}


def test_accuracy_checks_pass_within_the_bounds():
    ref = seg()
    test = seg(speed=0.2 * 1.019, duty=(0.51, 0.49, 0.5, 0.5, 0.519, 0.5), lags=(0, 184.9, 359, 180, 0, 176),
               cot=0.6 * 0.951)
    checks = {c["name"]: c for c in bench.accuracy_checks(test, ref)}
    assert all(c["pass"] for c in checks.values()), checks
    assert checks["speed"]["value"] == pytest.approx(0.019)
    assert checks["lags"]["value"] == pytest.approx(4.9)        # circular: 359 vs 0 is 1 deg
    assert checks["duty"]["text"] == "leg 5: 0.519 vs 0.500"
    assert checks["cot"]["value"] == pytest.approx(0.049)


@pytest.mark.parametrize("name, test", [
    ("speed", seg(speed=0.2 * 1.021)),
    ("duty", seg(duty=(0.5, 0.5, 0.5, 0.5, 0.5, 0.521))),
    ("lags", seg(lags=(0, 185.1, 0, 180, 0, 180))),
    ("touchdowns", seg(per_cycle=(1.0, 1.0, 1.0625, 1.0, 1.0, 1.0))),
    # The default step's error in the work done, with speed and timing unchanged (as the
    # explicit PD spring's at 5 ms: docs/simulator.md).
    ("cot", seg(cot=0.6 * 1.051)),
])
def test_accuracy_checks_fail_past_each_bound(name, test):
    checks = {c["name"]: c for c in bench.accuracy_checks(test, seg())}
    assert [n for n, c in checks.items() if not c["pass"]] == [name]


def test_an_unmeasured_figure_fails_the_check():
    test = seg()
    test["duty_factor"]["per_leg"][2] = None
    checks = {c["name"]: c for c in bench.accuracy_checks(test, seg())}
    assert not checks["duty"]["pass"] and checks["duty"]["value"] is None


def test_the_accuracy_table():
    results = {"tripod": {"checks": bench.accuracy_checks(seg(), seg())},
               "ripple": {"checks": bench.accuracy_checks(seg(speed=0.3), seg())},
               "wave": {"error": "no wave walk in the default log"}}
    lines = bench.accuracy_table(results)
    assert lines[0].startswith("| gait | speed")
    assert lines[2].startswith("| tripod | 0.2000 vs 0.2000 m/s (+0.00 %) |") and lines[2].endswith("| met |")
    assert "**✗**" in lines[3] and lines[3].endswith("| **not met** |")
    assert lines[4] == "| wave | no wave walk in the default log | | | | | **not met** |"
    assert lines[0].count("|") == lines[2].count("|") == lines[4].count("|") == 8


def test_the_mujoco_search_table_marks_both_rules():
    steps = [{"step_s": 0.001, "distance_m": 4.0, "error": 0.0, "ok": True, "pass": True, "rtf_wall": 50.0},
             {"step_s": 0.002, "distance_m": 4.06, "error": 0.015, "ok": True, "pass": True, "rtf_wall": 100.0},
             {"step_s": 0.0025, "distance_m": 4.1, "error": 0.025, "ok": True, "pass": False, "rtf_wall": 120.0},
             {"step_s": 0.005, "distance_m": 4.04, "error": 0.01, "ok": True, "pass": True, "rtf_wall": 200.0},
             {"step_s": 0.01, "distance_m": float("nan"), "error": float("nan"), "ok": False, "pass": False,
              "rtf_wall": 400.0}]
    s = {"integrator": "Euler", "damping": "joint", "reference_distance_m": 4.0, "reference_ok": True,
         "steps": steps, "chosen": steps[3], "strict": steps[1]}
    lines = mujoco_bench.search_table({"search": {"Euler, damper in the joints": s}})
    assert lines[0] == "| MuJoCo integrator | 1 ms distance | 1 ms | 2 ms | 2.5 ms | 5 ms | 10 ms |"
    assert lines[2] == ("| Euler, damper in the joints | 4.0000 m | +0.00 %, 50× | +1.50 %, 100× **strict** | "
                        "+2.50 %, 120× | +1.00 %, 200× **chosen** | diverged, fell or turned (400×) |")
    assert mujoco_bench.best_variant({"x": s}, "chosen") == ("x", steps[3])
    assert mujoco_bench.best_variant({"x": s}, "strict") == ("x", steps[1])


def test_the_command_stream_reproduces_the_simulators_interpolation():
    """Hermite segments from each tick's command to its target, reached one period later; a step
    of a fifth of the period evaluates each segment at its start and four points inside."""
    T, n = 0.01, 4
    t = np.arange(n) * T
    q = np.tile(np.linspace(0.1, 0.4, n)[:, None], (1, 12))
    qd = np.full((n, 12), 2.0)
    stream = mujoco_bench.TargetStream(t, q, qd, T)
    qc, qdc = mujoco_bench.command_stream(stream, np.zeros(12), T / 5)
    assert qc.shape == (5 * n, 12)
    assert qc[0, 0] == 0.0 and qdc[0, 0] == 0.0          # the first step starts from the hold at stand
    # At each tick (after the first) the command is the previous target, at its velocity.
    for k in range(1, n):
        assert qc[5 * k, 0] == pytest.approx(q[k - 1, 0], abs=1e-15)
        assert qdc[5 * k, 0] == pytest.approx(2.0, abs=1e-12)
    z, _ = mujoco_bench.command_stream(stream, np.zeros(12), T / 5, "zero_velocity_cubic")
    assert z[5, 0] == pytest.approx(q[0, 0], abs=1e-15)
    with pytest.raises(ValueError):
        mujoco_bench.command_stream(stream, np.zeros(12), 0.003)


@pytest.mark.parametrize("interpolation", ["hermite", "zero_velocity_cubic"])
def test_mujocos_command_stream_is_the_simulators_own(tmp_path, interpolation):
    """The commands fed to MuJoCo equal the simulator's (Simulation::commanded at the start of each
    physics step, printed by hexapod-sim-replay --commands) for a target stream of 60 ticks."""
    import yaml
    from hexapod_tools import paths
    from hexapod_tools.robot_model import RobotModel
    config = yaml.safe_load(paths.default_config().read_text())
    config["joint_control"]["interpolation"] = interpolation
    cfg = tmp_path / "config.yaml"
    cfg.write_text(yaml.safe_dump(config))
    robot = RobotModel.from_config(config)
    T = 1.0 / config["controller"]["rate_hz"]
    n = 60
    t = np.arange(n) * T
    phase = 2 * np.pi * t[:, None] + np.arange(12)[None, :]
    q = np.array(robot.stand_q)[None, :] + 0.2 * np.sin(phase)
    qd = 0.2 * 2 * np.pi * np.cos(phase)
    stream = mujoco_bench.TargetStream(t, q, qd, T)
    mujoco_bench.write_targets(stream, tmp_path / "targets.bin")
    out = mujoco_bench.sim_replay(tmp_path / "targets.bin", cfg, None, repeat=1,
                                  commands_path=tmp_path / "commands.bin")
    cpp = np.fromfile(tmp_path / "commands.bin", dtype="<f8").reshape(-1, 24)
    qc, qdc = mujoco_bench.command_stream(stream, robot.stand_q, out["dt_s"], interpolation)
    assert cpp.shape == (n * out["steps_per_tick"], 24)
    assert np.max(np.abs(cpp[:, :12] - qc)) < 1e-12
    assert np.max(np.abs(cpp[:, 12:] - qdc)) < 1e-9
    assert out["repeats_identical"]


def test_targets_from_a_lock_step_log():
    """The first target at each tick, up to the last state (the answer to the final state is never
    applied); a log that is not lock-step from t = 0 is refused."""
    from types import SimpleNamespace

    class States:   # a table as logread has it: a length and columns
        t = np.array([0.0, 0.01, 0.02, 0.03])

        def __len__(self):
            return 4
    t = np.array([0.0, 0.0, 0.01, 0.02, 0.03])
    q = np.arange(5)[:, None] * np.ones((5, 12))
    data = SimpleNamespace(targets=SimpleNamespace(t=t, q=q, qd=q), state=States())
    s = mujoco_bench.targets_from_log(data, 0.01)
    assert list(s.t) == [0.0, 0.01, 0.02]
    assert list(s.q[:, 0]) == [0.0, 2.0, 3.0]
    assert s.seconds == pytest.approx(0.03)
    data.targets.t = np.array([0.0, 0.02, 0.03, 0.04, 0.05])
    with pytest.raises(ValueError, match="not a lock-step run"):
        mujoco_bench.targets_from_log(data, 0.01)


def test_the_lockstep_factor_is_timed_from_the_first_target_not_from_the_start_up_wait():
    # A run whose first state was lost: 0.1 s of its 0.3 s went to waiting for the controller.
    log = ("hexapod-simulator: mode lockstep, lcm 'memq://', physics 200 Hz, control 100 Hz\n"
           "hexapod-simulator: lock-step from the first target: 0.200 s wall (100.0x)\n"
           "hexapod-simulator: simulated 20.000 s in 0.300 s wall (66.7x), 2000 targets accepted, 0 rejected\n")
    assert bench.lockstep_factor(log) == pytest.approx(100.0)
    # A simulator that never took a target, or an older one without the line, gives no figure
    # rather than the whole loop's.
    assert bench.lockstep_factor(log.replace("from the first target", "from elsewhere")) is None
    assert bench.lockstep_factor("hexapod-simulator: simulated 0.000 s in 0.300 s wall (0.0x)\n") is None
