"""tools/hexapod learn (issue 16, item 2 and 3): the refined gait library, the cost, PI^BB, and
the search on the process pool and on Ray with the same seeds."""
import argparse
import json
import subprocess
import sys

import numpy as np
import pytest

from hexapod_tools import learn, paths

REFINED = {"tripod": {"gait.swing_height_b_m": 0.04, "gait.foot_path.lift_shape_b": 5}}


@pytest.fixture(scope="module")
def module():
    return paths.rollout_module()


def test_a_refined_library_walks_from_its_file_as_from_the_refinement(module, tmp_path):
    path = tmp_path / "tripod_gait_library.txt"
    module.train_library(refine=REFINED, out=str(path))
    text = path.read_text()
    assert "refine tripod gait.swing_height_b_m 0.04" in text and "refine tripod gait.foot_path.lift_shape_b 5" in text
    from_file = module.rollout(gait="tripod", duration_s=3, gait_library=str(path))
    from_refine = module.rollout(gait="tripod", duration_s=3, refine=REFINED)
    shipped = module.rollout(gait="tripod", duration_s=3)
    assert np.array_equal(from_file["states"], from_refine["states"])
    assert not np.array_equal(from_file["states"], shipped["states"])   # the refinement changed the walk
    # The config's own inputs are still checked against the file's.
    other = tmp_path / "other.yaml"
    other.write_text(paths.default_config().read_text().replace("swing_height_b_m: 0.05", "swing_height_b_m: 0.04"))
    with pytest.raises(ValueError, match="gait.swing_height_b_m: library 0.05, config 0.04"):
        module.rollout(config=str(other), gait="tripod", duration_s=1, gait_library=str(path))


def test_the_controller_loads_a_refined_library(module, tmp_path):
    path = tmp_path / "lib.txt"
    module.train_library(refine=REFINED, out=str(path))
    r = subprocess.run([str(paths.executable("hexapod-controller")), "--gait-library", str(path), "--check-log",
                        str(tmp_path / "missing.lcmlog")], capture_output=True, text=True, timeout=60)
    # The library loads: what fails is the missing log, not the library.
    assert "gait library" not in r.stderr and "refine" not in r.stderr, r.stderr
    bad = tmp_path / "bad.txt"
    bad.write_text(path.read_text().replace("refine tripod gait.foot_path.lift_shape_b 5",
                                            "refine tripod gait.stride_a_m 0.04"))
    r = subprocess.run([str(paths.executable("hexapod-controller")), "--gait-library", str(bad)],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "'gait.stride_a_m' is not a refinable field" in r.stderr, r.stderr


@pytest.mark.parametrize("refine,match", [({"tripod": {"gait.period_s": 2.0}}, "not a refinable field"),
                                          ({"tripod": {"gait.foot_path.lift_shape_b": 4.5}}, "not an integer"),
                                          ({"tripod": {"gait.swing_height_b_m": -1}}, "outside"),
                                          ({"stand": {}}, "tripod, ripple or wave")])
def test_a_bad_refinement_is_a_value_error_that_names_it(module, refine, match):
    with pytest.raises(ValueError, match=match):
        module.rollout(gait="tripod", duration_s=1, refine=refine)


def _judged(**ratios):
    base = {"duty": 0.2, "lags": 0.3, "touchdowns": 1.0 / 1.05, "height": 0.3, "attitude": 0.2, "speed": 0.01}
    base.update(ratios)
    return {"ok": True, "cot": 0.6, "speed": 0.2, "ratios": base}


def test_the_cost_rewards_a_lower_cost_of_transport_and_punishes_every_bound():
    reference = {"cot": 0.6, "speed": 0.2}
    clean = learn.cost(_judged(touchdowns=0.5), reference, 12)
    assert clean == pytest.approx(1.0)
    cheaper = dict(_judged(touchdowns=0.5), cot=0.45)
    assert learn.cost(cheaper, reference, 12) == pytest.approx(0.75)
    # A case built to fail: one extra touchdown in 8 cycles (1.125 per cycle) costs more than the
    # whole cost of transport saved by the cheaper gait.
    chatter = dict(cheaper, ratios=dict(cheaper["ratios"], touchdowns=1.125 / 1.05))
    assert learn.cost(chatter, reference, 12) > clean + 1.0
    for name in learn.PENALISED:
        assert learn.cost(dict(cheaper, ratios=dict(cheaper["ratios"], **{name: 1.1})), reference, 12) > clean + 1.0
    slower = dict(cheaper, speed=0.2 * 0.94)
    assert learn.cost(slower, reference, 12) > clean + 1.0
    assert learn.cost({"ok": False, "t_reached_s": 3.0}, reference, 12) == pytest.approx(learn.FAIL_COST + 0.75)


def test_the_bounds_envelope_cost_takes_the_cost_of_transport_from_the_base_alone():
    names = ["base", "r1", "r2"]
    references = {"base": {"cot": 0.6, "speed": 0.2}, "r1": {"cot": 0.3, "speed": 0.2}, "r2": {"cot": 0.6, "speed": 0.2}}
    clean = _judged(touchdowns=0.5)
    cheap_base = [dict(clean, cot=0.45), dict(clean, cot=0.6), clean]  # r1 costs twice its shipped gait
    # all: the mean of the three ratios (0.75, 2, 1); bounds: the base's 0.75 and no penalties.
    assert learn.candidate_cost(cheap_base, names, references, 12) == pytest.approx((0.75 + 2.0 + 1.0) / 3)
    assert learn.candidate_cost(cheap_base, names, references, 12, "bounds") == pytest.approx(0.75)
    # A bound broken in one envelope config counts in both, as its share of the mean.
    broken = [cheap_base[0], dict(clean, ratios=dict(clean["ratios"], lags=1.1)), clean]
    penalty = learn.hinge(1.1)
    assert learn.candidate_cost(broken, names, references, 12, "bounds") == pytest.approx(0.75 + penalty / 3)
    # A base rollout that fails costs its failure, not a cost of transport.
    failed = [{"ok": False, "t_reached_s": 6.0}, clean, clean]
    assert learn.candidate_cost(failed, names, references, 12, "bounds") == pytest.approx((learn.FAIL_COST + 0.5) / 3)


def test_pibb_finds_the_minimum_of_a_quadratic_in_the_box():
    target = np.array([0.2, 0.7, 0.55])
    search = learn.PiBB([0.5, 0.5, 0.5], 0.2, 12, seed=3)
    for _ in range(40):
        xs = search.ask()
        search.tell(xs, [float(np.sum((x - target) ** 2)) for x in xs])
    assert np.max(np.abs(search.mean - target)) < 0.03
    assert all(np.all((x >= 0) & (x <= 1)) for x in search.ask())


def _args(tmp_path, backend, **kw):
    args = argparse.Namespace(config=paths.default_config(), generations=2, population=4, sigma=0.15,
                              duration=4.0, settle=1.0, envelope=0, envelope_seed=7, envelope_cost="all",
                              resume=False, start_from=None,
                              backend=backend, jobs=2, ray_address=None)
    for k, v in kw.items():
        setattr(args, k, v)
    return args


def _search(args, out, method="cma"):
    import yaml
    backend = learn.make_backend(args)
    try:
        configs = learn.envelope_configs(yaml.safe_load(args.config.read_text()), 0, 7, out / "configs")
        references, _ = learn.shipped_references(backend, "tripod", configs, args.duration, args.settle)
        return learn.search(args, backend, out, method, 5, "tripod", configs, references, False)
    finally:
        backend.close()


def test_ray_gives_the_process_pool_s_result_with_the_same_seeds(tmp_path):
    pool = _search(_args(tmp_path, "pool"), tmp_path / "pool")
    ray = _search(_args(tmp_path, "ray"), tmp_path / "ray")
    assert len(pool["history"]) == 2 and len(pool["history"][0]["costs"]) == 4
    assert pool["best"] == ray["best"] and pool["best_cost"] == ray["best_cost"]
    assert [h["costs"] for h in pool["history"]] == [h["costs"] for h in ray["history"]]
    assert pool["best"] != pool["start"] or pool["best_cost"] < min(pool["history"][0]["costs"]) + 1e-12


@pytest.mark.parametrize("method", learn.METHODS)
def test_an_interrupted_search_resumes_to_the_uninterrupted_result(tmp_path, method):
    whole = _search(_args(tmp_path, "pool", generations=3), tmp_path / "whole", method)
    _search(_args(tmp_path, "pool", generations=1), tmp_path / "cut", method)
    resumed = _search(_args(tmp_path, "pool", generations=3, resume=True), tmp_path / "cut", method)
    assert [h["costs"] for h in resumed["history"]] == [h["costs"] for h in whole["history"]]
    assert resumed["best"] == whole["best"]
    record = json.loads((tmp_path / "cut" / "record.json").read_text())
    assert record["parameters"] == [p.name for p in learn.PARAMETERS] and record["seed"] == 5
    # A checkpoint made with other settings is refused, not mixed into the search.
    with pytest.raises(SystemExit) as refused:
        _search(_args(tmp_path, "pool", generations=4, resume=True, population=5), tmp_path / "cut", method)
    assert refused.value.code == 2


def test_the_help_documents_the_vector_the_cost_the_methods_and_the_backends():
    r = subprocess.run([sys.executable, "-m", "hexapod_tools", "learn", "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    for p in learn.PARAMETERS:
        assert p.name in r.stdout
    for word in ("cost of transport", "CMA-ES", "PI^BB", "pool", "ray", "--ray-address", "--resume"):
        assert word in r.stdout, word
    for bad in (["--method", "sgd"], ["--gait", "gallop"], ["--generations", "0"]):
        r = subprocess.run([sys.executable, "-m", "hexapod_tools", "learn", *bad, "--out", "/nonexistent/x"],
                           capture_output=True, text=True)
        assert r.returncode == 2 and "learn: error" in r.stderr, (bad, r.stderr)


def test_a_search_starts_from_the_refinement_of_the_libraries_it_is_given(module, tmp_path):
    import yaml
    path = tmp_path / "tripod_gait_library.txt"
    module.train_library(refine=REFINED, out=str(path))
    base = yaml.safe_load(paths.default_config().read_text())
    args = argparse.Namespace(start_from=[path])
    start = learn.refinement(learn.start_point(args, base, "tripod"))
    assert start["gait.swing_height_b_m"] == 0.04 and start["gait.foot_path.lift_shape_b"] == 5
    # The fields it does not refine, and the gaits it does not refine, start from the config's values.
    shipped = dict(zip([p.name for p in learn.PARAMETERS], learn.base_values(base, "tripod")))
    assert start["gait.foot_path.landing_speed_m_per_s"] == shipped["gait.foot_path.landing_speed_m_per_s"]
    assert learn.refinement(learn.start_point(args, base, "ripple")) == learn.refinement(
        learn.start_point(argparse.Namespace(start_from=None), base, "ripple"))


class _RecordingBackend:
    """Judges every task as the same clean walk; keeps the tasks (no rollout runs)."""

    def __init__(self, cot_of):
        self.tasks, self.cot_of = [], cot_of

    def map(self, tasks):
        self.tasks += tasks
        return [{"ok": True, "pass_": True, "failed": [], "cot": self.cot_of(t), "speed": 0.2, "t_reached_s": 20.0}
                for t in tasks]


def test_the_final_check_walks_both_gaits_again_at_the_reference_physics_and_reports_it(tmp_path):
    import yaml
    from hexapod_tools import bench, learn_report

    def cot_of(task):  # the learned gait saves 30 % at the config's step and nothing at the reference
        dt = yaml.safe_load(open(task["config"]))["simulator"]["physics_dt_s"]
        return 0.7 if task["refine"] and dt != 0.001 else 1.0

    args = argparse.Namespace(config=paths.default_config(), check_count=2)
    backend = _RecordingBackend(cot_of)
    check = learn.final_check(args, backend, "ripple", {"gait.swing_height_b_m": 0.03}, tmp_path)
    configs = [yaml.safe_load(open(t["config"])) for t in backend.tasks]
    at_reference = [t for t, c in zip(backend.tasks, configs) if c["simulator"]["physics_dt_s"] == 0.001]
    assert len(at_reference) == 2 and [bool(t["refine"]) for t in at_reference] == [False, True]
    ref_config = yaml.safe_load(open(at_reference[0]["config"]))
    assert ref_config["ground"]["cvode_rtol"] == bench.REFERENCE_EDITS["ground.cvode_rtol"]
    assert ref_config["ground"]["cvode_atol_m"] == bench.REFERENCE_EDITS["ground.cvode_atol_m"]
    assert check["learned"]["cot"] == 0.7 and check["envelope"]["count"] == 2
    assert check["reference"]["learned"]["cot"] == 1.0
    line = learn_report.check_line("ripple", {"method": "cma", "seed": 1}, check)
    assert "30 % lower" in line and "at the 1 ms reference physics: cost of transport 1.000 against 1.000 (+0 %)" in line
