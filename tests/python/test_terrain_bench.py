"""tools/hexapod terrain-bench (docs/terrain.md): its judge on real rollouts over a 3 cm block, and on
the same states altered to hold each defect it exists to find (a stuck leg, a leg off the ground, a
fall, a walk that stops short), so that each of its checks is seen to fail."""
import copy
import subprocess
import sys

import numpy as np
import pytest

from hexapod_tools import rollout, terrain_bench

import changed_configs


@pytest.fixture(scope="module")
def block_walk(tmp_path_factory):
    path = changed_configs.write_changed(tmp_path_factory.mktemp("block"), {"terrain": {
        "kind": "steps", "steps_pattern": "blocks", "steps_height_m": 0.03, "steps_first_m": 0.3,
        "steps_spacing_m": 0.6, "steps_count": 2}})
    return rollout.run(config=path, gait="tripod", duration_s=20.0)


def with_contact(data, leg, value):
    altered = copy.deepcopy(data)
    contact = np.array(altered.state.fields["contact"], dtype=bool)
    t = np.asarray(altered.state.fields["t"], dtype=float)
    contact[t > 5.0, leg] = value
    altered.state.fields["contact"] = contact
    return altered


def r_per_cycle(data, summary, config):
    return terrain_bench.judge(data, summary, config, "tripod", 3.0)["touchdowns_per_cycle"]


def test_the_tripod_crosses_the_block_and_the_judge_passes_it(block_walk):
    data, summary, config = block_walk
    r = terrain_bench.judge(data, summary, config, "tripod", 3.0)
    assert r["success"], r
    assert r["stuck_legs"] == [] and r["off_ground_legs"] == [] and r["missed_touchdown_legs"] == []
    assert 0.85 < r["speed_over_design"] < 1.15
    assert r["heading_drift_deg_per_m"] < 5.0


def test_each_check_fails_on_states_that_hold_its_defect(block_walk):
    data, summary, config = block_walk
    stuck = terrain_bench.judge(with_contact(data, 1, True), summary, config, "tripod", 3.0)
    assert not stuck["success"] and stuck["stuck_legs"] == [2]
    off = terrain_bench.judge(with_contact(data, 4, False), summary, config, "tripod", 3.0)
    assert off["success"]  # a foot over a hollow is reported, not failed
    assert off["off_ground_legs"] == [5] and off["missed_touchdown_legs"] == [5]
    chatter = copy.deepcopy(data)
    contact = np.array(chatter.state.fields["contact"], dtype=bool)
    t = np.asarray(chatter.state.fields["t"], dtype=float)
    contact[(t > 5.0) & (np.arange(t.size) % 2 == 0), 0] = False  # leg 1 lifts every other sample
    chatter.state.fields["contact"] = contact
    bouncing = terrain_bench.judge(chatter, summary, config, "tripod", 3.0)
    assert bouncing["touchdowns_per_cycle"] > max(5.0, 2 * r_per_cycle(data, summary, config))
    fell = terrain_bench.judge(data, {**summary, "fell": True}, config, "tripod", 3.0)
    assert not fell["success"] and fell["fell"]
    short = terrain_bench.judge(data, summary, config, "tripod", 30.0)
    assert not short["success"] and not short["reached"]


def test_the_table_counts_successes_per_gait_and_law():
    results = {("step", "tripod", "open_loop"): {"success": True, "speed_over_design": 1.0,
                                                  "heading_drift_deg_per_m": 0.5},
               ("field-1", "tripod", "open_loop"): {"success": False, "fell": True, "reached": True, "speed_over_design": 0.5,
                                                     "heading_drift_deg_per_m": 2.0, "off_ground_legs": [3]},
               ("field-2", "tripod", "open_loop"): {"success": True, "speed_over_design": 1.0,
                                                     "heading_drift_deg_per_m": 1.0}}
    rows = terrain_bench.table(results, ["tripod"], ["open_loop"], ["step", "field-1", "field-2"])
    assert rows[2].split(" | ")[2] == "1 / 1 (100 %)"
    cells = rows[3].split(" | ")
    assert cells[2] == "1 / 2 (50 %)" and cells[3] == "0.75" and cells[4] == "1.50 (max 2.00)"
    assert cells[5] == "1" and cells[6] == "1"
    assert terrain_bench.failures(results) == ["- tripod, open_loop, field-1: fell"]


def test_help_documents_the_benchmark_and_bad_input_is_refused(tmp_path):
    out = subprocess.run([sys.executable, "-m", "hexapod_tools", "terrain-bench", "--help"], capture_output=True,
                         text=True)
    assert out.returncode == 0 and "--seeds" in out.stdout and "heightfield" in out.stdout
    bad = subprocess.run([sys.executable, "-m", "hexapod_tools", "terrain-bench", "--gaits", "gallop", "--doc", "-"],
                         capture_output=True, text=True)
    assert bad.returncode == 1 and "gallop" in bad.stderr


def test_on_the_block_the_touchdowns_are_placed_by_the_height_above_its_tread(block_walk):
    """The gait metrics place a touchdown within its sample by the foot's height above the surface
    under it (HEXAPOD_TERRAIN's clearance), not its world z: on the block's tread the world z is
    3 cm above the ground the foot lands on, which would clamp each landing to the first sample in
    contact. Built to fail: the same refinement on world z does that."""
    from hexapod_tools import metrics
    data, summary, config = block_walk
    t_all, mask = metrics._state_window(data, 1.0, 20.0)
    t = t_all[mask]
    contact = np.asarray(data.state.contact, dtype=bool)[mask]
    feet = np.asarray(data.state.foot_pos, dtype=float)[mask]
    clearance = metrics.terrain_under_feet(data, mask)[1]
    on_tread = inside_by_surface = inside_by_world_z = 0
    for leg in range(6):
        c = contact[:, leg]
        edge = np.flatnonzero(c[1:] & ~c[:-1]) + 1           # the first sample in contact
        starts = (t[edge] + t[edge - 1]) / 2
        by_surface = metrics.refine_touchdowns(starts, t, c, clearance[:, leg])
        by_world_z = metrics.refine_touchdowns(starts, t, c, feet[:, leg, 2])
        tread = (feet[edge, leg, 0] > 0.31) & (feet[edge, leg, 0] < 0.89)
        on_tread += int(tread.sum())
        # Placed within the sample: moved off both the midpoint and the first sample in contact.
        inside_by_surface += int(np.sum((by_surface != starts) & (by_surface < t[edge] - 1e-6) & tread))
        inside_by_world_z += int(np.sum((by_world_z != starts) & (by_world_z < t[edge] - 1e-6) & tread))
    # A foot still above the surface by more than its last sample's fall keeps the first sample in
    # contact either way (a slow landing); most land within the sample.
    assert on_tread >= 6
    assert inside_by_surface >= 0.7 * on_tread, (inside_by_surface, on_tread)
    assert inside_by_world_z == 0, (inside_by_world_z, on_tread)
