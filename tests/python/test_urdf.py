"""The URDF (and MJCF) of `tools/hexapod urdf` against the robot the simulator builds.

The reference is the project's own C++: `hexapod-robot-probe` (tests/bench/robot_probe.cpp,
built with the project) builds the simulator's ODE world from the config (SimModel, SimWorld)
and prints its bodies' masses and inertias, its hinges' anchors, axes and stops, and, for
joint vectors given on its input, the feet by the project's kinematics
(hexapod::forwardKinematics, common/src/kinematics.cpp) and by ODE. The URDF is parsed by
yourdfpy and compiled by MuJoCo; each is held against that output.
"""
import json
import subprocess
import sys

import numpy as np
import pytest

from hexapod_tools import paths
from hexapod_tools.robot_model import RobotModel

mujoco = pytest.importorskip("mujoco")
yourdfpy = pytest.importorskip("yourdfpy")

TOL_M = 1e-9       # the bound on positions
EXACT = 1e-12      # masses, inertias and axes are the same doubles up to rounding


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    out = tmp_path_factory.mktemp("urdf")
    urdf, mjcf = out / "hexapod.urdf", out / "hexapod.xml"
    run = subprocess.run([sys.executable, "-m", "hexapod_tools", "urdf", "--config", str(paths.default_config()),
                          "--out", str(urdf), "--mjcf", str(mjcf)], capture_output=True, text=True,
                         cwd=paths.ROOT / "tools")
    assert run.returncode == 0, run.stderr
    return urdf, mjcf


@pytest.fixture(scope="module")
def joint_vectors():
    """20 random joint vectors within the joint limits (seeded)."""
    model = RobotModel.from_config(paths.default_config())
    rng = np.random.default_rng(17)
    lo = np.array([j.lower for j in model.revolute_joints])
    hi = np.array([j.upper for j in model.revolute_joints])
    return lo + (hi - lo) * rng.random((20, 12))


@pytest.fixture(scope="module")
def probe(joint_vectors):
    exe = paths.executable("hexapod-robot-probe")
    text = "\n".join(" ".join(repr(float(x)) for x in q) for q in joint_vectors) + "\n"
    out = subprocess.run([str(exe), "--config", str(paths.default_config())], input=text, capture_output=True,
                         text=True, check=True)
    data = json.loads(out.stdout)
    data["bodies"] = {b["name"]: b for b in data["bodies"]}
    data["hinges"] = {h["name"]: h for h in data["hinges"]}
    assert len(data["feet"]) == len(joint_vectors)
    return data


def mj_name(m, kind, i):
    return mujoco.mj_id2name(m, kind, i)


def inertia_world(m, d, body_id):
    """A MuJoCo body's inertia about its centre, in world axes (MuJoCo stores principal moments
    and the principal frame, whose axes it may reorder)."""
    R = d.ximat[body_id].reshape(3, 3)
    return R @ np.diag(m.body_inertia[body_id]) @ R.T


def ode_inertia_world(b):
    R = np.array(b["rot"]).reshape(3, 3)
    return R @ np.array(b["inertia"]).reshape(3, 3) @ R.T


def test_the_probe_agrees_with_itself(probe):
    """The project's kinematics and ODE's own foot positions are one robot (a check of the probe)."""
    for feet in probe["feet"]:
        assert np.max(np.abs(np.subtract(feet["kinematics"], feet["ode"]))) < TOL_M


def test_urdf_parses_with_yourdfpy(files, probe):
    urdf, _ = files
    robot = yourdfpy.URDF.load(str(urdf), load_meshes=False, build_scene_graph=True)
    links = {link.name: link for link in robot.robot.links}
    assert set(probe["bodies"]) <= set(links)
    total = sum(link.inertial.mass for link in links.values() if link.inertial is not None)
    assert total == pytest.approx(probe["total_mass_kg"], abs=EXACT)
    for name, b in probe["bodies"].items():
        inertial = links[name].inertial
        assert inertial.mass == pytest.approx(b["mass"], abs=EXACT)
        assert np.allclose(inertial.inertia, np.array(b["inertia"]).reshape(3, 3), rtol=0, atol=EXACT)
    joints = {j.name: j for j in robot.robot.joints}
    for name, h in probe["hinges"].items():
        j = joints[name]
        assert j.type == "revolute"
        assert np.allclose(j.axis, h["axis"], atol=EXACT)
        assert j.limit.lower == pytest.approx(h["lo"], abs=EXACT)
        assert j.limit.upper == pytest.approx(h["hi"], abs=EXACT)


def test_yourdfpy_forward_kinematics_puts_the_feet_where_the_project_does(files, probe):
    urdf, _ = files
    robot = yourdfpy.URDF.load(str(urdf), load_meshes=False, build_scene_graph=True)
    names = [f"leg{j // 2 + 1}_{'knee' if j % 2 else 'hip'}" for j in range(12)]
    order = [robot.actuated_joint_names.index(n) for n in names]
    for feet in probe["feet"]:
        cfg = np.zeros(12)
        cfg[order] = feet["q"]
        robot.update_cfg(cfg)
        got = np.array([robot.get_transform(f"leg{n}_foot", "body")[:3, 3] for n in range(1, 7)])
        assert np.max(np.abs(got.ravel() - feet["kinematics"])) < TOL_M


def test_urdf_compiles_in_mujoco_with_the_ode_models_masses_inertias_and_axes(files, probe):
    urdf, _ = files
    m = mujoco.MjModel.from_xml_path(str(urdf))
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)   # qpos 0: the zero pose, every link straight down
    assert mujoco.mj_getTotalmass(m) == pytest.approx(probe["total_mass_kg"], abs=EXACT)
    z0 = np.array([0.0, 0.0, probe["body_start_z_m"]])
    for name, b in probe["bodies"].items():
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        assert i >= 0, name
        assert m.body_mass[i] == pytest.approx(b["mass"], abs=EXACT)
        # The centre of mass in the zero pose, relative to the body's centre.
        assert np.max(np.abs(d.xipos[i] - (np.array(b["pos"]) - z0))) < TOL_M
        assert np.allclose(inertia_world(m, d, i), ode_inertia_world(b), rtol=0, atol=EXACT)
    assert m.njnt == 12
    for name, h in probe["hinges"].items():
        j = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert j >= 0, name
        assert m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
        assert np.allclose(d.xaxis[j], h["axis"], atol=EXACT)
        assert np.max(np.abs(d.xanchor[j] - (np.array(h["anchor"]) - z0))) < TOL_M
        assert m.jnt_limited[j]
        assert tuple(m.jnt_range[j]) == pytest.approx((h["lo"], h["hi"]), abs=EXACT)


def _mujoco_feet(m, d, q, qpos_base=None):
    names = [f"leg{j // 2 + 1}_{'knee' if j % 2 else 'hip'}" for j in range(12)]
    if qpos_base is not None:
        d.qpos[:7] = qpos_base
    for k, n in enumerate(names):
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)]] = q[k]
    mujoco.mj_kinematics(m, d)
    return np.array([d.xpos[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"leg{n}_foot")] for n in range(1, 7)])


def test_mujoco_puts_the_feet_of_20_random_joint_vectors_where_the_project_does(files, probe):
    urdf, _ = files
    m = mujoco.MjModel.from_xml_path(str(urdf))
    d = mujoco.MjData(m)
    worst = 0.0
    for feet in probe["feet"]:
        got = _mujoco_feet(m, d, feet["q"])
        worst = max(worst, float(np.max(np.abs(got.ravel() - feet["kinematics"]))))
    assert worst < TOL_M, f"largest foot error {worst:.3g} m"


def test_the_mjcf_is_the_same_robot(files, probe, joint_vectors):
    """The MJCF writer, from the same description: the same masses, hinges and feet (on a free
    base at the simulator's start height), and PD actuators with the config's gains."""
    _, mjcf = files
    m = mujoco.MjModel.from_xml_path(str(mjcf))
    d = mujoco.MjData(m)
    assert mujoco.mj_getTotalmass(m) == pytest.approx(probe["total_mass_kg"], abs=EXACT)
    for name, b in probe["bodies"].items():
        i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
        assert m.body_mass[i] == pytest.approx(b["mass"], abs=EXACT)
    assert m.nu == 12 and m.nq == 19
    base = np.array([0.1, -0.2, 0.3, 1.0, 0.0, 0.0, 0.0])
    for feet in probe["feet"]:
        got = _mujoco_feet(m, d, feet["q"], base)
        assert np.max(np.abs(got.ravel() - (np.array(feet["kinematics"]) + np.tile(base[:3], 6)))) < TOL_M
    model = RobotModel.from_config(paths.default_config())
    for a, j in enumerate(model.revolute_joints):
        assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) == j.name
        assert m.actuator_gainprm[a, 0] == j.kp
        assert tuple(m.actuator_biasprm[a, :3]) == (0.0, -j.kp, -j.kd)
        assert tuple(m.actuator_forcerange[a]) == (-j.effort, j.effort)


def test_the_python_kinematics_matches_too(probe):
    """robot_model.foot_positions (used by the tools) is the same kinematics."""
    model = RobotModel.from_config(paths.default_config())
    for feet in probe["feet"]:
        got = model.foot_positions(feet["q"])
        assert np.max(np.abs(got.ravel() - feet["kinematics"])) < TOL_M
    quat = np.array([0.9, 0.1, -0.2, 0.3])
    quat /= np.linalg.norm(quat)
    poses = model.link_poses(np.zeros(12), (1.0, 2.0, 3.0), quat)
    assert np.allclose(poses["body"][:3, 3], (1.0, 2.0, 3.0))


def test_the_command_writes_to_stdout_and_refuses_a_missing_config(tmp_path):
    run = subprocess.run([sys.executable, "-m", "hexapod_tools", "urdf"], capture_output=True, text=True,
                         cwd=paths.ROOT / "tools")
    assert run.returncode == 0 and run.stdout.startswith("<?xml") and "<robot" in run.stdout
    run = subprocess.run([sys.executable, "-m", "hexapod_tools", "urdf", "--config", str(tmp_path / "none.yaml")],
                         capture_output=True, text=True, cwd=paths.ROOT / "tools")
    assert run.returncode == 1 and "not found" in run.stderr


def test_the_mjcf_robot_stands_on_its_pd_actuators():
    """One second at the standing targets: the body sinks onto its feet by millimetres, stays level
    and where it started (the MJCF is a robot that MuJoCo can simulate, not only a tree of frames)."""
    model = RobotModel.from_config(paths.default_config())
    m = mujoco.MjModel.from_xml_string(model.to_mjcf(timestep=0.002))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    z0 = float(d.qpos[2])
    d.ctrl[:] = model.ctrl_from_targets(np.array(model.stand_q), np.zeros(12))
    for _ in range(500):
        mujoco.mj_step(m, d)
    assert abs(d.qpos[2] - z0) < 0.005
    assert np.max(np.abs(d.qpos[:2])) < 0.005       # soft contact creeps a little (2 mm here)
    assert abs(d.qpos[3]) > 0.9999                 # the quaternion's w: level within a degree
    assert np.max(np.abs(d.qpos[7:] - model.stand_q)) < 0.05
