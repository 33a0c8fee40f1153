"""replay --check names the instruction level a log was recorded at when it differs from the checking
controller's; run records both processes' --build-info in run.json. Fake controllers stand in for the
real ones: they print the --build-info they are given and the verdict they are told to give."""
import json
import os
import stat
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

import synthetic
from hexapod_tools import logread, metrics, replay, run

ROOT = Path(__file__).resolve().parents[2]

V3 = {"isa": "x86-64-v3", "march": "x86-64-v3", "compiler": "GNU 12.2.0", "build_type": "Release", "flags": "-O3"}
ICELAKE = {"isa": "native", "march": "icelake-server", "compiler": "GNU 12.2.0", "build_type": "Release",
           "flags": "-O3 -march=native"}
ZEN = dict(ICELAKE, march="znver3")


def fake_controller(directory, build_info=None, verdict=0, junk_build_info=None):
    """A hexapod-controller in directory/bin: --build-info prints `build_info` (exits 2 like a controller
    built before the flag when None), --check-log prints a verdict and exits with `verdict`."""
    exe = directory / "bin" / "hexapod-controller"
    exe.parent.mkdir(parents=True, exist_ok=True)
    if junk_build_info is not None:
        answer = f"echo '{junk_build_info}'; exit 0"
    elif build_info is None:
        answer = 'echo "hexapod-controller: unknown option or missing value: --build-info" >&2; exit 2'
    else:
        answer = f"echo '{json.dumps(build_info)}'; exit 0"
    exe.write_text("#!/bin/sh\n"
                   'if [ "$1" = --help ]; then echo "  --check-log LOG"; exit 0; fi\n'
                   f'if [ "$1" = --build-info ]; then {answer}; fi\n'
                   f'echo "check: fake verdict {verdict}"; exit {verdict}\n')
    exe.chmod(exe.stat().st_mode | stat.S_IEXEC)
    return exe


@pytest.fixture(scope="module")
def source_log(tmp_path_factory):
    d = tmp_path_factory.mktemp("log")
    synthetic.write_log(d / "hexapod.lcmlog", synthetic.Params(duration_s=1.0))
    return d


def run_dir(source_log, tmp_path, build=None, run_json=True):
    """A copy of the synthetic run with a run.json whose build entry is `build` (absent when None)."""
    d = synthetic.copy_run_dir(source_log, tmp_path / "run")
    if run_json:
        record = {"mode": "lockstep", "controller_options": ["--gait", "ripple"]}
        if build is not None:
            record["build"] = build
        (d / "run.json").write_text(json.dumps(record))
    return d


def check(d, tmp_path, **fake):
    fake_controller(tmp_path / "build", **fake)
    env = dict(os.environ, PYTHONPATH=str(ROOT / "tools"), HEXAPOD_BUILD_DIR=str(tmp_path / "build"))
    return subprocess.run([sys.executable, "-m", "hexapod_tools", "replay", str(d), "--check"],
                          capture_output=True, text=True, env=env, timeout=120)


def notes(result):
    return [line for line in result.stdout.splitlines() if line.startswith("replay: note:")]


# ---------------------------------------------------------------- the check's notes

@pytest.mark.parametrize("recorded, mine", [(V3, ICELAKE), (ICELAKE, V3), (ICELAKE, ZEN)])
def test_a_log_from_another_instruction_level_is_named_before_the_check(source_log, tmp_path, recorded, mine):
    d = run_dir(source_log, tmp_path, {"controller": recorded, "simulator": recorded})
    result = check(d, tmp_path, build_info=mine)
    assert result.returncode == 0, result.stderr
    (note,) = notes(result)
    assert replay.describe_build(recorded) in note and replay.describe_build(mine) in note
    assert recorded["march"] in note and mine["march"] in note
    assert "docs/determinism.md" in note
    lines = result.stdout.splitlines()
    assert lines.index(note) < next(i for i, line in enumerate(lines) if line.startswith("check: "))
    assert "check failed" not in result.stdout         # it passed: nothing to blame


def test_a_failed_check_names_the_other_instruction_level_as_the_likely_cause(source_log, tmp_path):
    d = run_dir(source_log, tmp_path, {"controller": V3, "simulator": V3})
    result = check(d, tmp_path, build_info=ICELAKE, verdict=1)
    assert result.returncode == 1                      # the controller's verdict, passed on
    last = result.stdout.splitlines()[-1]
    assert last.startswith("replay: the check failed; likely cause")
    assert "x86-64-v3" in last and "icelake-server" in last


def test_the_same_instruction_level_gives_no_note(source_log, tmp_path):
    d = run_dir(source_log, tmp_path, {"controller": V3, "simulator": V3})
    result = check(d, tmp_path, build_info=dict(V3, compiler="GNU 12.3.0"), verdict=1)
    assert result.returncode == 1
    assert notes(result) == [] and "instruction level" not in result.stdout


@pytest.mark.parametrize("case", ["no run.json", "no build entry", "recorded without --build-info",
                                  "run.json does not parse"])
def test_a_log_whose_build_is_not_recorded_is_said_to_be_of_unknown_level(source_log, tmp_path, case):
    build = {"no build entry": None, "recorded without --build-info": {"controller": None, "simulator": None},
             "no run.json": None, "run.json does not parse": None}[case]
    d = run_dir(source_log, tmp_path, build, run_json=case != "no run.json")
    if case == "run.json does not parse":
        (d / "run.json").write_text("{not json")
    result = check(d, tmp_path, build_info=V3, verdict=1)
    assert result.returncode == 1
    (note,) = notes(result)
    assert "recorded at is unknown" in note and "x86-64-v3" in note
    assert "the log's instruction level is unknown" in result.stdout.splitlines()[-1]


@pytest.mark.parametrize("fake", [{"build_info": None}, {"junk_build_info": "x86-64-v3, probably"}])
def test_a_controller_without_build_info_is_of_unknown_level_and_still_checks(source_log, tmp_path, fake):
    d = run_dir(source_log, tmp_path, {"controller": V3, "simulator": V3})
    result = check(d, tmp_path, verdict=0, **fake)
    assert result.returncode == 0, result.stderr
    (note,) = notes(result)
    assert "this controller does not say" in note and "x86-64-v3" in note
    assert "check: fake verdict 0" in result.stdout


def test_the_checks_exit_codes_are_passed_on_whatever_the_note(source_log, tmp_path):
    d = run_dir(source_log, tmp_path, {"controller": V3, "simulator": V3})
    for verdict in (0, 1, 2):
        assert check(d, tmp_path / str(verdict), build_info=ICELAKE, verdict=verdict).returncode == verdict


# ---------------------------------------------------------------- run.json's build entry

def test_build_info_reads_the_one_line_of_json_and_tolerates_an_executable_without_it(tmp_path):
    assert run.build_info(fake_controller(tmp_path / "a", build_info=ICELAKE)) == ICELAKE
    assert run.build_info(fake_controller(tmp_path / "b", build_info=None)) is None
    assert run.build_info(fake_controller(tmp_path / "c", junk_build_info="{half")) is None
    assert run.build_info(fake_controller(tmp_path / "d", junk_build_info="[1, 2]")) is None
    assert run.build_info(tmp_path / "missing") is None


def test_run_json_records_the_build_of_the_controller_and_of_the_simulator(source_log, tmp_path):
    """The summary written as run.json carries Run.builds (which execute fills from build_info before it
    starts the processes), in the form replay --check reads back."""
    r = run.Run.__new__(run.Run)
    r.args = SimpleNamespace(mode="lockstep", gait="ripple", lcm_url="memq://")
    r.duration, r.schedule, r.controller_options, r.processes = 1.0, "", [], {}
    r.out = synthetic.copy_run_dir(source_log, tmp_path / "run")
    r.builds = {"controller": run.build_info(fake_controller(tmp_path / "c", build_info=V3)),
                "simulator": run.build_info(fake_controller(tmp_path / "s", build_info=None))}
    data = logread.read_log(r.out, progress=False)
    summary = json.loads(json.dumps(r.summary(data, metrics, logread.channel_counts(data), [], [])))
    assert summary["build"] == {"controller": V3, "simulator": None}
    (r.out / "run.json").write_text(json.dumps(summary))
    assert replay.recorded_build(r.out / "hexapod.lcmlog") == (V3, "")
