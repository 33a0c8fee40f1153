"""tools/hexapod sweep: its cases, its config edits, its document, and a tiny sweep through the
real lock-step stack with cases built to fail (a robot too weak to stand, a period the
controller refuses), which must be marked fail with their reasons; and Ctrl-C."""
import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from hexapod_tools import metrics, netns, paths, sweep

ROOT = Path(__file__).resolve().parents[2]


def base_config():
    return yaml.safe_load(paths.default_config().read_text())


def sweep_cli(*args, timeout=300, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    return subprocess.run([sys.executable, "-m", "hexapod_tools", "sweep", *map(str, args)], capture_output=True,
                          text=True, timeout=timeout, env=env, **kw)


# ---------------------------------------------------------------- the cases

def test_single_mode_is_the_base_config_then_each_value_alone_at_its_ends_and_middle():
    base = base_config()
    cases = sweep.single_cases(base)
    assert cases[0].id == "shipped" and cases[0].edits == {}
    assert len(cases) == 1 + 3 * len(sweep.FACTORS)
    for f in sweep.FACTORS:
        mine = [c for c in cases if c.values and list(c.values) == [f.key]]
        assert [c.values[f.key] for c in mine] == [f.lo, f.middle(), f.hi], f.key
        for c in mine:
            value = c.values[f.key]
            # Only this factor's fields (and what goes with it) change.
            assert set(c.edits) == set(f.fields) | {p for p, _ in f.extra} | {kd for kd, _ in f.damping}, c.edits
            for path in f.fields:
                expected = sweep.get_path(base, path) * value if f.scale else value
                assert c.edits[path] == pytest.approx(expected, rel=1e-6), (path, c.edits[path])
            # kd follows kp so that the damping ratio kd / sqrt(kp) stays the base config's.
            for kd, kp in f.damping:
                ratio = c.edits[kd] / c.edits[kp] ** 0.5
                assert ratio == pytest.approx(sweep.get_path(base, kd) / sweep.get_path(base, kp) ** 0.5, rel=1e-5)


def test_the_envelope_is_issue_14s():
    env = {f.key: (f.lo, f.hi, f.scale) for f in sweep.FACTORS}
    assert env == {"mass": (1.5, 3.0, False), "ky": (0.5, 2.0, True), "kx": (0.5, 2.0, True),
                   "damp": (0.5, 2.0, True), "mu": (0.5, 1.0, False), "kp": (100.0, 300.0, False),
                   "period": (0.7, 2.0, False), "stride": (0.03, 0.06, False), "swing": (0.03, 0.06, False),
                   "dt": (0.001, 0.005, False), "rules": (20, 50, False)}
    assert dict(sweep.FACTOR_BY_KEY["mu"].extra) == {"ground.clamp_normal": True}
    assert set(sweep.FACTOR_BY_KEY["damp"].fields) == {"ground.by_n_s_per_m", "ground.bx_n_s_per_m"}
    assert set(sweep.FACTOR_BY_KEY["kp"].fields) == {"joint_control.hip_kp_n_m_per_rad",
                                                      "joint_control.knee_kp_n_m_per_rad"}
    assert dict(sweep.FACTOR_BY_KEY["kp"].damping) == {
        "joint_control.hip_kd_n_m_s_per_rad": "joint_control.hip_kp_n_m_per_rad",
        "joint_control.knee_kd_n_m_s_per_rad": "joint_control.knee_kp_n_m_per_rad"}


def test_random_cases_are_seeded_inside_the_envelope_and_take_every_value_at_once():
    base = base_config()
    a, b = sweep.random_cases(base, 60, 5), sweep.random_cases(base, 60, 5)
    assert [c.edits for c in a] == [c.edits for c in b]
    assert [c.edits for c in a] != [c.edits for c in sweep.random_cases(base, 60, 6)]
    for c in a:
        assert set(c.values) == set(sweep.FACTOR_BY_KEY)
        for key, v in c.values.items():
            f = sweep.FACTOR_BY_KEY[key]
            assert f.lo - 1e-12 <= v <= f.hi + 1e-12, (c.id, key, v)
        # The physics step is a whole fraction of the 10 ms control period (the simulator refuses others).
        n = 0.01 / c.values["dt"]
        assert abs(n - round(n)) < 1e-9
        assert isinstance(c.values["rules"], int)
    # The x0.5-x2 values are spread over both sides of x1.
    ky = [c.values["ky"] for c in a]
    assert min(ky) < 0.8 and max(ky) > 1.25


def test_config_field_values_are_written_as_typed_and_unknown_fields_are_refused(tmp_path):
    base = {"a": {"b": 1.0, "c": "x", "d": True}, "e": {"f": 1}}
    edits = dict(sweep.parse_field(t) for t in ("a.b=0.25", "a.c=off", "a.d=false"))
    path = tmp_path / "c.yaml"
    sweep.dump_config(sweep.make_config(base, edits), path)
    text = path.read_text()
    assert "c: off" in text and "d: false" in text      # off stays the word off, not false
    back = yaml.safe_load(text)
    assert back["a"]["b"] == 0.25 and back["a"]["d"] is False
    with pytest.raises(KeyError):
        sweep.make_config(base, {"a.zz": 1})
    for bad in ("a.b", "=1", "a.b="):
        with pytest.raises(ValueError):
            sweep.parse_field(bad)
    assert sweep.parse_compare("a.c=off,on") == ("a.c", ["off", "on"])
    with pytest.raises(ValueError):
        sweep.parse_compare("a.c=off")


def test_a_cases_own_change_wins_over_config_field_and_compare(tmp_path):
    base = {"simulator": {"physics_dt_s": 0.005}, "gait": {"coupling_k": 2.0}}
    case = sweep.Case("dt-0p001", "physics step 1 ms", edits={"simulator.physics_dt_s": 0.001})
    other = sweep.Case("shipped", "the base config, unchanged")
    args = argparse.Namespace(gait_list=["wave"], compare_key="simulator.physics_dt_s", compare_values=[0.005, 0.002],
                              duration=20, settle=4, run_timeout=70, engine="lcm")
    jobs = sweep.jobs_for(args, base, {"gait.coupling_k": 1.5}, [case, other], tmp_path)
    steps = {(j.case.id, j.compare): j.edits["simulator.physics_dt_s"] for j in jobs}
    assert steps == {("dt-0p001", "0.005"): 0.001, ("dt-0p001", "0.002"): 0.001,
                     ("shipped", "0.005"): 0.005, ("shipped", "0.002"): 0.002}
    assert all(j.edits["gait.coupling_k"] == 1.5 for j in jobs)


def test_compare_runs_every_case_under_each_value(tmp_path):
    r = sweep_cli("--mode", "single", "--compare", "gait.coupling_k=1.5,2.5", "--gaits", "wave", "--list")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip().splitlines()[-1] == \
        f"{1 + 3 * len(sweep.FACTORS)} cases x 1 gaits x 2 values of gait.coupling_k = {2 * (1 + 3 * len(sweep.FACTORS))} runs"


def test_each_worker_has_cpus_of_its_own():
    assert sweep.cpu_sets(2, [0, 1]) == [[0], [1]]
    assert sweep.cpu_sets(2, [0, 1, 2, 3]) == [[0, 1], [2, 3]]
    assert sweep.cpu_sets(3, [0, 1]) == [[0], [1], [0]]


@pytest.mark.parametrize("args, message", [
    (["--mode", "grid"], "unknown mode grid"),
    (["--gaits", "tripod,gallop"], "unknown gait gallop"),
    (["--duration", "3", "--settle", "3"], "--settle must be"),
    (["--config-field", "gait.period"], "expected key=value"),
    (["--config-field", "gait.no_such_field=1"], "'gait.no_such_field' is not in the base config"),
    (["--compare", "ground=1,2"], "is a section of the config"),
    (["--compare", "gait.period_s=1"], "two values or more"),
    (["--mode", "cases"], "needs at least one --case"),
    (["--case", "no colon"], "expected NAME:key=value"),
    (["--config", "/nonexistent.yaml"], "does not exist"),
    (["--jobs", "0"], "--jobs must be >= 1"),
])
def test_bad_input_exits_2_with_a_message(args, message):
    r = sweep_cli(*args, "--list")
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert message in r.stderr, r.stderr


def test_help_documents_the_envelope_and_every_option():
    r = sweep_cli("--help")
    assert r.returncode == 0
    for word in ("--mode", "--count", "--seed", "--gaits", "--duration", "--jobs", "--out", "--doc", "--compare",
                 "--config-field", "--resume", "robot.body.mass_kg", "ground.ky_n_per_m", "elanfis.rules",
                 "Ctrl-C", "1.05 touchdowns"):
        assert word in r.stdout, word


# ---------------------------------------------------------------- the document, from given results

def _result(case, gait, cmp, ratios, status=None, reason=""):
    checks = []
    for name in metrics.CHECK_NAMES:
        ratio = ratios.get(name, 0.5)
        bound = metrics.WALKING_BOUNDS[name]
        checks.append({"name": name, "what": name, "value": None if ratio is None else ratio * bound,
                       "bound": bound, "ratio": ratio, "pass": ratio is not None and ratio <= 1.0, "note": ""})
    failed = [c for c in checks if not c["pass"]]
    worst = max(failed or checks, key=lambda c: c["ratio"] if c["ratio"] is not None else math.inf)["name"]
    return {"key": f"{case}|{gait}|{cmp}", "case": case, "gait": gait, "compare": cmp, "dir": "",
            "status": status or ("fail" if failed else "pass"), "reason": reason or ("x" if failed else ""),
            "checks": checks, "worst": worst, "wall_s": 1.0}


def test_the_document_has_a_table_per_gait_pass_counts_and_a_heat_map_side_by_side(tmp_path):
    doc = tmp_path / "docs" / "robustness.md"
    r = sweep_cli("--mode", "cases", "--case", "a:", "--case", "b:gait.period_s=1.2", "--gaits", "tripod,wave",
                  "--compare", "gait.coupling_k=1.5,2.5", "--doc", doc, "--list")
    assert r.returncode == 0, r.stderr
    parser = __import__("argparse").ArgumentParser()
    sweep.add_arguments(parser)
    args = parser.parse_args(["--mode", "cases", "--case", "a:", "--case", "b:gait.period_s=1.2", "--gaits",
                              "tripod,wave", "--compare", "gait.coupling_k=1.5,2.5", "--doc", str(doc)])
    base, fixed, cases = sweep._prepare(args)
    results = {}
    for res in (_result("a", "tripod", "1.5", {}), _result("a", "tripod", "2.5", {"touchdowns": 2.0}),
                _result("a", "wave", "1.5", {"lags": 1.4}), _result("a", "wave", "2.5", {}),
                _result("b", "tripod", "1.5", {}), _result("b", "tripod", "2.5", {}),
                _result("b", "wave", "1.5", {"lags": None}, reason="controller failed (exit code 2)")):
        results[res["key"]] = res          # b, wave, 2.5: not run
    meta = {"date": "today", "machine": sweep.machine(), "build": {"build_dir": "b", "controller": None},
            "git": {"commit": "abc", "dirty": False}, "config_sha": "0", "wall_s": 60.0}
    figures = sweep.write_document(args, cases, results, meta, interrupted=True)
    text = doc.read_text()
    assert figures == [doc.parent / "figures" / "robustness_cases.png"] and figures[0].stat().st_size > 5000
    assert "![heat map, cases](figures/robustness_cases.png)" in text
    assert "**Interrupted:** 7 of 8 runs" in text
    assert "| cases, gait.coupling_k = 1.5 | 2 / 2 | 0 / 2 | 2 / 4 (50 %) |" in text
    assert "| cases, gait.coupling_k = 2.5 | 1 / 2 | 1 / 2 (1 run) | 2 / 4 (50 %) |" in text
    assert "| case | change | 1.5: verdict | 1.5: worst (value / bound) | 1.5: why it failed | 2.5: verdict |" in text
    tripod = text[text.index("### cases: tripod"):text.index("### cases: wave")]
    assert "| a | the base config, unchanged | pass | duty 0.025 / 0.05 |  | **FAIL** | touchdowns 2.1 / 1.05 | x |" in tripod
    wave = text[text.index("### cases: wave"):]
    assert "| b | gait.period_s = 1.2 | **FAIL** | lags not measured | controller failed (exit code 2) | not run |" in wave
    assert "tools/hexapod sweep --mode cases --case a: --case b:gait.period_s=1.2 --gaits tripod,wave" in text
    assert "Intel" in text or "CPU" in text


# ---------------------------------------------------------------- through the real lock-step stack

def _stack_or_skip():
    for name in ("hexapod-controller", "hexapod-simulator"):
        if not (paths.bin_dir() / name).exists():
            pytest.skip(f"{name} is not built in {paths.bin_dir()}")
    if netns.namespace_unavailable() and not netns.has_multicast_route():
        pytest.skip(f"no private LCM network here: {netns.namespace_unavailable()}, and no multicast route")


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """Three cases x tripod, 3 s each: the base config, a robot that cannot stand (joints limited
    to 0.5 N m, a fortieth of the shipped 20 N m: they cannot hold the 8 kg robot up), and a
    period the controller refuses (it cannot sample a 0.05 s cycle at 100 Hz)."""
    _stack_or_skip()
    out = tmp_path_factory.mktemp("sweep")
    doc = out / "docs" / "robustness.md"
    r = sweep_cli("--mode", "cases", "--case", "shipped:", "--case", "weak:joint_control.torque_limit_n_m=0.5",
                  "--case", "refused:gait.period_s=0.05", "--gaits", "tripod", "--duration", 3, "--settle", 1,
                  "--jobs", 2, "--out", out / "runs", "--doc", doc, "--progress", "never")
    results = {}
    if (out / "runs" / "results.jsonl").exists():
        for line in (out / "runs" / "results.jsonl").read_text().splitlines():
            res = json.loads(line)
            results[res["case"]] = res
    return r, doc, results


def test_a_tiny_sweep_writes_the_table_and_the_heat_map(tiny):
    r, doc, results = tiny
    assert r.returncode == 0, r.stdout + r.stderr
    assert sorted(results) == ["refused", "shipped", "weak"]
    text = doc.read_text()
    fig = doc.parent / "figures" / "robustness_cases.png"
    assert fig.exists() and fig.stat().st_size > 5000
    assert "### cases: tripod" in text
    for case in ("shipped", "weak", "refused"):
        assert any(line.startswith(f"| {case} |") for line in text.splitlines()), case
    assert "hexapod-controller --build-info" in text and '"isa"' in text
    # The base config's walk was judged on every check (whatever the verdict).
    shipped = results["shipped"]
    assert [c["name"] for c in shipped["checks"]] == metrics.CHECK_NAMES
    assert all(c["value"] is not None for c in shipped["checks"])
    assert "sweep: cases: passed tripod" in r.stdout


def test_a_robot_that_cannot_stand_is_a_fail_because_it_fell(tiny):
    _, doc, results = tiny
    weak = results["weak"]
    assert weak["status"] == "fail"
    assert "fell" in weak["reason"], weak["reason"]
    height = next(c for c in weak["checks"] if c["name"] == "height")
    assert not height["pass"] and height["ratio"] > 1
    row = next(line for line in doc.read_text().splitlines() if line.startswith("| weak |"))
    assert "**FAIL**" in row and "fell" in row


def test_a_run_that_errors_is_a_fail_with_the_processes_message_not_a_crash(tiny):
    r, doc, results = tiny
    refused = results["refused"]
    assert refused["status"] == "fail"
    assert "controller failed" in refused["reason"] and "hexapod-controller" in refused["reason"], refused["reason"]
    row = next(line for line in doc.read_text().splitlines() if line.startswith("| refused |"))
    assert "**FAIL**" in row and "controller failed" in row


def test_the_rollout_engine_judges_every_case_as_the_processes_do(tiny, tmp_path):
    """--engine rollout (one process, no LCM, no log) on the same three cases: the same verdicts
    and the same checks, to the bit, as the three processes over LCM."""
    _, _, by_lcm = tiny
    out = tmp_path / "runs"
    r = sweep_cli("--mode", "cases", "--case", "shipped:", "--case", "weak:joint_control.torque_limit_n_m=0.5",
                  "--case", "refused:gait.period_s=0.05", "--gaits", "tripod", "--duration", 3, "--settle", 1,
                  "--jobs", 2, "--out", out, "--doc", tmp_path / "robustness.md", "--progress", "never",
                  "--engine", "rollout")
    assert r.returncode == 0, r.stdout + r.stderr
    by_rollout = {json.loads(line)["case"]: json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()}
    for case in ("shipped", "weak"):
        assert by_rollout[case]["status"] == by_lcm[case]["status"], case
        assert by_rollout[case]["checks"] == by_lcm[case]["checks"], case
    assert "fell" in by_rollout["weak"]["reason"]
    # The refusal is the same error, with its message, as the controller process's.
    message = by_lcm["refused"]["reason"].split("hexapod-controller: ", 1)[1].split(": ", 1)[1]
    assert by_rollout["refused"]["status"] == "fail" and "the rollout refused it" in by_rollout["refused"]["reason"]
    assert message[:60] in by_rollout["refused"]["reason"], \
        (message, by_rollout["refused"]["reason"])
    assert "--engine rollout" in (tmp_path / "robustness.md").read_text()


def test_ctrl_c_stops_the_runs_and_writes_what_is_done(tmp_path):
    _stack_or_skip()
    doc = tmp_path / "robustness.md"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"))
    cmd = [sys.executable, "-m", "hexapod_tools", "sweep", "--mode", "cases", "--gaits", "tripod,ripple,wave",
           "--duration", "20", "--settle", "4", "--jobs", "2", "--out", str(tmp_path / "runs"), "--doc", str(doc),
           "--progress", "never"]
    for k in range(4):
        cmd += ["--case", f"c{k}:"]
    before = set(subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout.split())
    # SIGINT back to its default in the sweep: a suite started in the background by a shell
    # without job control inherits SIGINT ignored, and Python then never raises
    # KeyboardInterrupt (the fresh-clone CI run, started so, saw the sweep finish and exit 0).
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    results = tmp_path / "runs" / "results.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and proc.poll() is None:
        if results.exists() and results.read_text().strip():
            break
        time.sleep(0.2)
    assert proc.poll() is None, "the sweep ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, out + err
    done = [json.loads(line) for line in results.read_text().splitlines()]
    assert 1 <= len(done) < 12
    text = doc.read_text()
    assert f"**Interrupted:** {len(done)} of 12 runs" in text
    assert "not run" in text
    # The runs under way were stopped, and their namespaces deleted with them.
    after = set(subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout.split())
    assert not [n for n in after - before if n.startswith("hexapod-sweep-")]


def test_resume_runs_only_what_is_missing_and_refuses_other_settings(tiny, tmp_path):
    r, doc, results = tiny
    out = Path(results["shipped"]["dir"]).parents[1]
    again = sweep_cli("--mode", "cases", "--case", "shipped:", "--case", "weak:joint_control.torque_limit_n_m=0.5",
                      "--case", "refused:gait.period_s=0.05", "--gaits", "tripod", "--duration", 3, "--settle", 1,
                      "--jobs", 2, "--out", out, "--doc", tmp_path / "again.md", "--progress", "never", "--resume")
    assert again.returncode == 0, again.stdout + again.stderr
    assert "= 3 runs (3 already done)" in again.stdout
    assert "| weak |" in (tmp_path / "again.md").read_text()
    other = sweep_cli("--mode", "cases", "--case", "shipped:", "--gaits", "tripod", "--duration", 4, "--settle", 1,
                      "--out", out, "--doc", tmp_path / "other.md", "--progress", "never", "--resume")
    assert other.returncode == 2 and "other settings" in other.stderr, other.stdout + other.stderr


def test_refine_from_walks_the_learned_foot_path_in_every_case(tmp_path):
    """--refine-from: each case trains the library again with the learned gait's refinement; the
    runs differ from the shipped foot path's, and the document says which values were walked."""
    module = paths.rollout_module()
    library = tmp_path / "tripod_gait_library.txt"
    refine = {"gait.swing_height_b_m": 0.03, "gait.foot_path.lift_shape_b": 4}
    module.train_library(refine={"tripod": refine}, out=str(library))
    results = {}
    for name, extra in (("shipped", []), ("learned", ["--refine-from", library])):
        out = tmp_path / name
        r = sweep_cli("--mode", "cases", "--case", "base:", "--case", "heavy:robot.body.mass_kg=2.5", "--gaits",
                      "tripod", "--duration", 4, "--settle", 1, "--jobs", 2, "--out", out, "--doc",
                      tmp_path / f"{name}.md", "--progress", "never", "--engine", "rollout", *extra)
        assert r.returncode == 0, r.stdout + r.stderr
        results[name] = {json.loads(line)["case"]: json.loads(line)
                         for line in (out / "results.jsonl").read_text().splitlines()}
    for case in ("base", "heavy"):
        assert results["learned"][case]["checks"] != results["shipped"][case]["checks"], case
    text = (tmp_path / "learned.md").read_text()
    assert "tripod walks the learned foot path" in text and "`gait.swing_height_b_m` 0.03" in text
    assert f"--refine-from {library}" in text
    # Refused: a library without refinements, a missing file, or the LCM engine.
    plain = tmp_path / "plain.txt"
    module.train_library(out=str(plain))
    for args, message in ((["--refine-from", plain, "--engine", "rollout"], "no 'refine' lines"),
                          (["--refine-from", tmp_path / "none.txt", "--engine", "rollout"], "does not exist"),
                          (["--refine-from", library], "needs --engine rollout")):
        r = sweep_cli("--mode", "cases", "--case", "base:", "--gaits", "tripod", "--out", tmp_path / "x", *args)
        assert r.returncode == 2 and message in r.stderr, (args, r.stderr)
