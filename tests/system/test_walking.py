"""Issue 6's "Must show": each gait walked 20 s, transitions in one run, speed
from the period, convergence from random phases. Lock-step runs (deterministic)
through `tools/hexapod run`; the numbers come from hexapod_tools.metrics, the
same code `run` and `report` print. Runs are shared between tests through
module-scoped fixtures. Bounds are the issue's; docs/results.md has the figures.
"""
import math
import os
import stat
import sys

import numpy as np
import pytest
import yaml

from system_support import OUT, load_log, run

from hexapod_tools import metrics, paths

SETTLE_S = 4.0           # start-up ramp (1 s) and settling, skipped for the steady-state checks
DURATION_S = 20
# Largest per-tick joint-target change allowed in a transition run: 1.25 x the
# largest per-tick change of the walking gaits themselves (wave, 5.4 deg/tick,
# docs/motion.md), 6.75 deg.
MAX_TICK_STEP_DEG = 1.25 * 5.4


# Touchdown lags (the feet, from HEXAPOD_STATE contact) may differ from Table 4.1's
# by the same 10 deg as TestEachGait allows in steady state: the lock-step gaits
# settle 3.6 (ripple) to 7.2 deg (tripod) off.
TOUCHDOWN_LAG_TOL_DEG = 10.0


def _touchdown_lag_errors(data, gait, period, t0=None, t1=None):
    """(leg-1 cycle start times, largest lag error of each cycle, deg): each leg's lag
    from its step touchdown in leg 1's cycle (metrics.touchdown_lags) against Table 4.1's.
    The step touchdowns are the gait metrics' (metrics.step_touchdown_times: each cycle's
    longest contact, a bounce at landing bridged, the time read within the sample).
    A cycle in which some leg does not touch down counts as 180 deg off."""
    starts, lags = metrics.touchdown_lags(metrics.step_touchdown_times(data, period, t0, t1))
    expected = np.array(metrics.expected_lags_deg(gait))
    err = np.abs(metrics.circ_diff_deg(lags, expected))
    return starts, np.where(np.isnan(err), 180.0, err).max(axis=1)


def _config():
    return yaml.safe_load(paths.default_config().read_text())


def _walk(name, *args):
    out = OUT / f"walking_{name}"
    result = run(out, "--mode", "lockstep", "--quiet", *args, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    data = load_log(out)
    return data, yaml.safe_load((out / "config.yaml").read_text())


@pytest.fixture(scope="module", params=["tripod", "ripple", "wave"])
def gait_run(request):
    data, config = _walk(request.param, "--gait", request.param, "--duration", DURATION_S)
    m = metrics.gait_metrics(data, config, settle_s=SETTLE_S)
    (segment,) = m["segments"]
    print(f"{request.param}: {segment}")
    return request.param, data, config, segment


class TestEachGait:
    """Each gait, 20 s (one run per gait, shared by these checks)."""

    def test_duty_factor_is_the_gaits(self, gait_run):
        gait, _, _, m = gait_run
        expected = {"tripod": 0.5, "ripple": 0.75, "wave": 5 / 6}[gait]
        per_leg = m["duty_factor"]["per_leg"]
        assert all(abs(d - expected) <= 0.05 for d in per_leg), f"{gait}: duty {per_leg}, expected {expected:.3f}"


    def test_touchdown_lags_are_table_4_1s(self, gait_run):
        gait, _, _, m = gait_run
        lags = m["phase_lag_deg"]
        assert lags["touchdown_max_error"] is not None
        assert lags["touchdown_max_error"] <= 10.0, f"{gait}: lags {lags['touchdown']} vs {lags['expected']}"


    def test_body_stays_up_and_level(self, gait_run):
        gait, data, config, _ = gait_run
        # Throughout: the whole run, not only the settled window.
        whole = metrics.gait_metrics(data, config)
        stand = config["robot"]["stand_height_m"]
        assert whole["body_height_m"]["min"] > 0.7 * stand, whole["body_height_m"]
        assert whole["roll_deg"]["max_abs"] < 10.0 and whole["pitch_deg"]["max_abs"] < 10.0


    def test_forward_speed_is_the_design_speed(self, gait_run):
        gait, _, _, m = gait_run
        ratio = m["forward_speed_m_s"] / m["design_speed_m_s"]
        assert abs(ratio - 1.0) <= 0.15, f"{gait}: {m['forward_speed_m_s']:.3f} vs design {m['design_speed_m_s']:.3f} m/s"


    def test_heading_drifts_under_5_deg_per_metre(self, gait_run):
        gait, _, _, m = gait_run
        assert m["distance_m"] > 1.0
        assert m["heading_drift_deg_per_m"] < 5.0, f"{gait}: {m['heading_drift_deg_per_m']:.2f} deg/m"


# ------------------------------------------------------------------ transitions

SCHEDULE = "0:tripod,8:ripple,16:wave,24:tripod"
TRANSITIONS_S = 32
SWITCHES = [(float(t), g) for t, g in (e.split(":") for e in SCHEDULE.split(","))][1:]


@pytest.fixture(scope="module")
def transition_run():
    data, config = _walk("transitions", "--schedule", SCHEDULE, "--duration", TRANSITIONS_S)
    return data, config


class TestTransitions:
    """Tripod, ripple, wave, tripod in one run (shared by these checks)."""

    def test_transitions_reach_the_new_lags_within_two_cycles(self, transition_run):
        # Judged by the feet: every leg-1 cycle that begins two cycles or more
        # after the switch (and ends before the next) has each leg touching down
        # at the new gait's Table 4.1 lag.
        data, config = transition_run
        period = config["gait"]["period_s"]
        ends = [s for s, _ in SWITCHES[1:]] + [TRANSITIONS_S]
        for (start, gait), end in zip(SWITCHES, ends):
            starts, err = _touchdown_lag_errors(data, gait, period, start, end)
            judged = starts >= start + 2 * period - 1e-9
            print(f"{gait} at {start} s: touchdown lag error per cycle from {start + 2 * period} s: "
                  f"{np.round(err[judged], 1)} deg")
            assert np.count_nonzero(judged) >= 4, f"{gait} at {start} s: only {np.count_nonzero(judged)} cycles"
            worst = err[judged].max()
            assert worst <= TOUCHDOWN_LAG_TOL_DEG, \
                f"{gait} at {start} s: touchdown lags {worst:.1f} deg off two cycles after the switch"


    def test_transitions_do_not_fall(self, transition_run):
        data, config = transition_run
        m = metrics.gait_metrics(data, config)
        assert m["body_height_m"]["min"] > 0.7 * config["robot"]["stand_height_m"]
        assert m["roll_deg"]["max_abs"] < 10.0 and m["pitch_deg"]["max_abs"] < 10.0
        assert m["forward_speed_m_s"] > 0.05


    def test_transitions_keep_the_joint_targets_continuous(self, transition_run):
        data, _ = transition_run
        step = np.degrees(np.abs(np.diff(data.targets.q, axis=0))).max()
        print(f"largest per-tick joint-target change: {step:.2f} deg (bound {MAX_TICK_STEP_DEG:.2f})")
        assert step < MAX_TICK_STEP_DEG


# ------------------------------------------------------------------------ speed

def test_doubling_the_period_halves_the_speed():
    period = _config()["gait"]["period_s"]
    speeds = []
    for p in (period, 2 * period):
        data, config = _walk(f"period_{p:g}", "--gait", "tripod", "--period", p, "--duration", DURATION_S)
        speeds.append(metrics.gait_metrics(data, config, settle_s=2 * SETTLE_S)["forward_speed_m_s"])
    ratio = speeds[0] / speeds[1]
    print(f"speeds {speeds[0]:.4f} and {speeds[1]:.4f} m/s, ratio {ratio:.3f}")
    assert abs(ratio - 2.0) <= 0.2


# ------------------------------------------------------------------ convergence

def _build_dir_with_random_phases(tmp, seed):
    """A build directory whose hexapod-controller adds --random-phases SEED
    (tools/hexapod run has no such option; the controller does)."""
    real = paths.build_dir()
    (tmp / "bin").mkdir(parents=True, exist_ok=True)
    for name in ("hexapod-simulator",):
        link = tmp / "bin" / name
        if not link.exists():
            link.symlink_to(real / "bin" / name)
    # lib/ holds the logger's deep receive queue (tools/logger_queue): without it
    # the logger keeps LCM's queue of 30 and a busy machine drops messages.
    for name in ("lcmtypes", "lib"):
        if not (tmp / name).exists():
            (tmp / name).symlink_to(real / name)
    wrapper = tmp / "bin" / "hexapod-controller"
    wrapper.write_text(f'#!/bin/sh\nexec "{real / "bin" / "hexapod-controller"}" "$@" --random-phases {seed}\n')
    wrapper.chmod(wrapper.stat().st_mode | stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH)
    return tmp


def test_lags_converge_from_random_phases(tmp_path, monkeypatch):
    build = _build_dir_with_random_phases(tmp_path / "build", seed=7)
    monkeypatch.setenv("HEXAPOD_BUILD_DIR", str(build))
    data, config = _walk("random_phases", "--gait", "tripod", "--duration", 10)
    # The premise, from the controller's phases: the run starts off the limit cycle.
    lags = metrics.cpg_lags_deg(data.cpg.phase[:1])
    start_err = np.abs(metrics.circ_diff_deg(lags, metrics.expected_lags_deg("tripod"))).max()
    assert start_err > 20.0, "the run did not start off the limit cycle"
    # The verdict, from the feet: the touchdown lags reach Table 4.1's tripod and
    # stay there. Cycles are counted once the legs are stepping (after the
    # amplitude ramp-in, gait.transition_s): before, every foot is down.
    period = config["gait"]["period_s"]
    starts, err = _touchdown_lag_errors(data, "tripod", period)
    stepping = starts >= config["gait"]["transition_s"]
    starts, err = starts[stepping], err[stepping]
    assert len(starts) > 0, "the legs never stepped"
    off = np.flatnonzero(err > TOUCHDOWN_LAG_TOL_DEG)
    # The first cycle from which every cycle is within the tolerance (inf: the last one is not).
    first_good = off[-1] + 1 if len(off) else 0
    converged_at = starts[first_good] if first_good < len(starts) else math.inf
    print(f"initial largest CPG lag error {start_err:.1f} deg; touchdown lag error per cycle "
          f"{np.round(err, 1)} deg; within {TOUCHDOWN_LAG_TOL_DEG:g} deg from t = {converged_at:.2f} s")
    assert converged_at < 5.0
    assert np.count_nonzero(starts >= converged_at) >= 4, "too few cycles after convergence to judge"
    m = metrics.gait_metrics(data, config, settle_s=6.0)
    assert m["body_height_m"]["min"] > 0.7 * config["robot"]["stand_height_m"]
