"""The robot of config/hexapod.yaml as the ODE model builds it, written as URDF or MJCF.

One description (`RobotModel.from_config`) holds what simulator/src/sim_model.cpp and
sim_world.cpp make of `robot:`:

- **body**: a box, `length_m` along x, `width_m` along y, `thickness_m` along z, its mass
  uniform (ODE's `dMassSetBoxTotal`), its frame at its centre. It is the floating base.
- **legs 1-6** (fore-left, middle-left, hind-left, fore-right, middle-right, hind-right; joint
  index 2 (leg - 1) + 0 hip, + 1 knee, as in joint_targets_t): a hip at
  (hip_x_m[front|middle|back], +-hip_y_m, hip_z_m) in the body frame, a thigh box, a knee
  `thigh.length_m` below the hip, a shank box and the foot `shank.length_m` below the knee,
  in the zero pose (every link straight down, which is joint angle 0 in the project).
  A link's box has `width_m` along x, `thickness_m` along y (the hinge axis) and `length_m`
  along the leg; its mass is uniform. Both hinges turn about the body's -y axis (a positive
  angle swings the foot forward, common/include/hexapod/kinematics.hpp), within
  `hip_limits_rad` and `knee_limits_rad` (ODE's hinge stops), driven by torques up to
  `joint_control.torque_limit_n_m`.
- **collision**: with `ground.link_collision` the body, thighs and shanks collide with the
  ground as their boxes, except that the shank's box stops `shank_contact_margin_m` (half the
  shank) short of the foot (SimModel::shank_contact_margin_m). The foot is a point: its ground
  force is the Table 2.2 spring-damper integrated by CVODE (ground_force.cpp), which no URDF
  collision shape describes; the URDF gives the foot a frame (link `legN_foot`, fixed joint),
  the MJCF a small sphere for MuJoCo's own contact.

Each link frame sits at its joint (the thigh's at the hip, the shank's at the knee, the foot's
at the tip), with the body's axes in the zero pose; the inertial origin is the box's centre,
half a link below its joint. `link_poses` and `foot_positions` are the same kinematics in
numpy (the project's C++ is common/src/kinematics.cpp).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

LEG_NAMES = ("fore-left", "middle-left", "hind-left", "fore-right", "middle-right", "hind-right")
NUM_LEGS = 6
NUM_JOINTS = 12
HINGE_AXIS = (0.0, -1.0, 0.0)
# URDF requires a velocity limit on a revolute joint; the simulator has none. This one is far
# above anything the PD reaches (the joints' fastest commanded speed is a few rad/s).
URDF_VELOCITY_LIMIT_RAD_S = 100.0
# The MJCF's foot: a sphere of this radius centred on the foot point (MuJoCo needs a shape to
# collide; the simulator's foot is a point with the Table 2.2 ground force).
MJCF_FOOT_RADIUS_M = 0.005


def box_inertia(mass: float, sx: float, sy: float, sz: float):
    """The principal moments of a uniform box about its centre (ODE's dMassSetBoxTotal)."""
    return (mass / 12.0 * (sy * sy + sz * sz), mass / 12.0 * (sx * sx + sz * sz), mass / 12.0 * (sx * sx + sy * sy))


@dataclass
class Box:
    size: tuple          # full side lengths along the link frame's x, y, z (m)
    center: tuple        # box centre in the link frame (m)


@dataclass
class Link:
    name: str
    mass: float                      # kg (0: a frame only)
    com: tuple = (0.0, 0.0, 0.0)     # in the link frame
    inertia: tuple = (0.0, 0.0, 0.0)  # principal moments about the com, link axes (kg m^2)
    visual: Box | None = None
    collision: Box | None = None


@dataclass
class Joint:
    name: str
    kind: str                   # "revolute" or "fixed"
    parent: str
    child: str
    origin: tuple               # child frame origin in the parent frame (zero pose: no rotation)
    axis: tuple = HINGE_AXIS
    lower: float = 0.0
    upper: float = 0.0
    effort: float = 0.0         # N m
    kp: float = 0.0             # joint_control gains (PD on the interpolated target)
    kd: float = 0.0
    index: int = -1             # joint_targets_t index (revolute joints)


@dataclass
class RobotModel:
    name: str
    links: list
    joints: list
    thigh_m: float
    shank_m: float
    hip_body_m: list             # per leg, the hip in the body frame
    stand_height_m: float
    body_start_z_m: float        # the simulator's initial body height (SimModel::body_start_z_m)
    stand_q: list                # the standing pose, per joint index
    gravity_m_per_s2: float
    torque_limit_n_m: float
    link_collision: bool
    source: str = ""
    config: dict = field(default_factory=dict, repr=False)

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_config(cls, config) -> "RobotModel":
        """`config`: a path to a hexapod.yaml or its parsed dict."""
        source = ""
        if not isinstance(config, dict):
            import yaml
            source = str(config)
            config = yaml.safe_load(Path(config).read_text())
        r, jc = config["robot"], config["joint_control"]
        body, thigh, shank = r["body"], r["thigh"], r["shank"]
        l1, l2 = float(thigh["length_m"]), float(shank["length_m"])
        hip_lo, hip_hi = (float(x) for x in r["hip_limits_rad"])
        knee_lo, knee_hi = (float(x) for x in r["knee_limits_rad"])
        effort = float(jc["torque_limit_n_m"])
        link_collision = bool(config.get("ground", {}).get("link_collision", False))
        margin = 0.5 * l2   # SimModel::shank_contact_margin_m

        b = (float(body["length_m"]), float(body["width_m"]), float(body["thickness_m"]))
        links = [Link("body", float(body["mass_kg"]), (0.0, 0.0, 0.0), box_inertia(float(body["mass_kg"]), *b),
                      visual=Box(b, (0.0, 0.0, 0.0)), collision=Box(b, (0.0, 0.0, 0.0)) if link_collision else None)]
        joints = []
        hips = []
        stand = standing_pose(l1, l2, float(r["stand_height_m"]))
        stand_q = []
        for leg in range(NUM_LEGS):
            hip = (float(r["hip_x_m"][leg % 3]), float(r["hip_y_m"]) if leg < 3 else -float(r["hip_y_m"]),
                   float(r["hip_z_m"]))
            hips.append(hip)
            n = leg + 1
            for part, spec, length in (("thigh", thigh, l1), ("shank", shank, l2)):
                m = float(spec["mass_kg"])
                size = (float(spec["width_m"]), float(spec["thickness_m"]), length)
                coll = None
                if link_collision:
                    if part == "thigh":
                        coll = Box(size, (0.0, 0.0, -0.5 * length))
                    else:  # cut from the foot end: the box shifts towards the knee
                        coll = Box((size[0], size[1], length - margin), (0.0, 0.0, -0.5 * length + 0.5 * margin))
                links.append(Link(f"leg{n}_{part}", m, (0.0, 0.0, -0.5 * length), box_inertia(m, *size),
                                  visual=Box(size, (0.0, 0.0, -0.5 * length)), collision=coll))
            links.append(Link(f"leg{n}_foot", 0.0))
            joints.append(Joint(f"leg{n}_hip", "revolute", "body", f"leg{n}_thigh", hip, HINGE_AXIS,
                                hip_lo, hip_hi, effort, float(jc["hip_kp_n_m_per_rad"]),
                                float(jc["hip_kd_n_m_s_per_rad"]), 2 * leg))
            joints.append(Joint(f"leg{n}_knee", "revolute", f"leg{n}_thigh", f"leg{n}_shank", (0.0, 0.0, -l1),
                                HINGE_AXIS, knee_lo, knee_hi, effort, float(jc["knee_kp_n_m_per_rad"]),
                                float(jc["knee_kd_n_m_s_per_rad"]), 2 * leg + 1))
            joints.append(Joint(f"leg{n}_foot", "fixed", f"leg{n}_shank", f"leg{n}_foot", (0.0, 0.0, -l2)))
            stand_q += [stand[0], stand[1]]
        sim = config.get("simulator", {})
        return cls(
            name="hexapod", links=links, joints=joints, thigh_m=l1, shank_m=l2, hip_body_m=hips,
            stand_height_m=float(r["stand_height_m"]),
            body_start_z_m=float(r["stand_height_m"]) - float(r["hip_z_m"]) + float(sim.get("initial_drop_m", 0.0)),
            stand_q=stand_q, gravity_m_per_s2=float(sim.get("gravity_m_per_s2", 9.81)),
            torque_limit_n_m=effort, link_collision=link_collision, source=source, config=config)

    # ------------------------------------------------------------------ queries
    def link(self, name: str) -> Link:
        return next(x for x in self.links if x.name == name)

    @property
    def revolute_joints(self):
        """In joint_targets_t order."""
        return sorted((j for j in self.joints if j.kind == "revolute"), key=lambda j: j.index)

    @property
    def total_mass_kg(self) -> float:
        return sum(x.mass for x in self.links)

    def link_poses(self, q, base_pos=(0.0, 0.0, 0.0), base_quat=(1.0, 0.0, 0.0, 0.0)) -> dict:
        """{link name: 4x4 pose in the world} for joint vector q (joint_targets_t order) and the
        body's pose (quat w, x, y, z, body to world, as robot_state_t has it)."""
        q = np.asarray(q, dtype=float)
        world = np.eye(4)
        world[:3, :3] = quat_to_matrix(base_quat)
        world[:3, 3] = base_pos
        poses = {"body": world}
        by_parent = {}
        for j in self.joints:
            by_parent.setdefault(j.parent, []).append(j)
        stack = ["body"]
        while stack:
            parent = stack.pop()
            for j in by_parent.get(parent, []):
                local = np.eye(4)
                local[:3, 3] = j.origin
                if j.kind == "revolute":
                    local[:3, :3] = axis_angle_matrix(j.axis, q[j.index])
                poses[j.child] = poses[parent] @ local
                stack.append(j.child)
        return poses

    def foot_positions(self, q, base_pos=(0.0, 0.0, 0.0), base_quat=(1.0, 0.0, 0.0, 0.0)) -> np.ndarray:
        """(6, 3): each foot tip in the world, as robot_state_t.foot_pos."""
        poses = self.link_poses(q, base_pos, base_quat)
        return np.array([poses[f"leg{n}_foot"][:3, 3] for n in range(1, NUM_LEGS + 1)])

    # ------------------------------------------------------------------ writers
    def to_urdf(self, mujoco_hints: bool = True) -> str:
        """URDF 1.0. mujoco_hints adds MuJoCo's <mujoco><compiler .../></mujoco> extension (other
        parsers ignore it) so that MuJoCo keeps the foot frames and the inertias as given."""
        out = ['<?xml version="1.0"?>',
               f'<!-- Generated by tools/hexapod urdf from {self.source or "a config"}: the ODE model of '
               'simulator/src/sim_world.cpp. Do not edit; regenerate. -->',
               f'<robot name="{self.name}">']
        if mujoco_hints:
            out += ['  <mujoco>',
                    '    <compiler angle="radian" fusestatic="false" discardvisual="false" balanceinertia="false"/>',
                    '  </mujoco>']
        for link in self.links:
            out.append(f'  <link name="{link.name}">')
            if link.mass > 0:
                ix, iy, iz = link.inertia
                out += ['    <inertial>',
                        f'      <origin xyz="{_v(link.com)}" rpy="0 0 0"/>',
                        f'      <mass value="{_n(link.mass)}"/>',
                        f'      <inertia ixx="{_n(ix)}" ixy="0" ixz="0" iyy="{_n(iy)}" iyz="0" izz="{_n(iz)}"/>',
                        '    </inertial>']
            for tag, box in (("visual", link.visual), ("collision", link.collision)):
                if box is None:
                    continue
                out += [f'    <{tag}>',
                        f'      <origin xyz="{_v(box.center)}" rpy="0 0 0"/>',
                        f'      <geometry><box size="{_v(box.size)}"/></geometry>',
                        f'    </{tag}>']
            out.append('  </link>')
        for j in self.joints:
            out += [f'  <joint name="{j.name}" type="{j.kind}">',
                    f'    <parent link="{j.parent}"/>',
                    f'    <child link="{j.child}"/>',
                    f'    <origin xyz="{_v(j.origin)}" rpy="0 0 0"/>']
            if j.kind == "revolute":
                out += [f'    <axis xyz="{_v(j.axis)}"/>',
                        f'    <limit lower="{_n(j.lower)}" upper="{_n(j.upper)}" effort="{_n(j.effort)}" '
                        f'velocity="{_n(URDF_VELOCITY_LIMIT_RAD_S)}"/>']
            out.append('  </joint>')
        out.append('</robot>')
        return "\n".join(out) + "\n"

    def to_mjcf(self, timestep: float | None = None, integrator: str = "implicitfast",
                foot_radius_m: float = MJCF_FOOT_RADIUS_M, actuators: bool = True,
                damping: str = "actuator") -> str:
        """MJCF of the same robot on a floor, floating: a free joint on the body, the same links,
        inertias, hinges and limits, the collision boxes, a sphere at each foot, and one PD
        actuator per joint with the config's gains and torque limit:

            force = clamp(kp (ctrl - q) - kd qd, +-torque_limit),  ctrl = q_cmd + (kd / kp) qd_cmd

        which is the simulator's kp (q_cmd - q) + kd (qd_cmd - qd) (simulation.cpp) with the
        velocity target folded into ctrl. damping="joint" moves the - kd qd term to the joint's
        own damping (which MuJoCo's Euler integrator, unlike an actuator's velocity bias, treats
        implicitly); the torque limit then bounds kp (ctrl - q) only, not the damper's share. The keyframe "start" is the simulator's initial state
        (body at body_start_z_m, raised by the foot radius so the spheres rest on the floor,
        joints at the standing pose, at rest). Contacts are MuJoCo's default soft contact."""
        if damping not in ("actuator", "joint"):
            raise ValueError(f"damping: 'actuator' or 'joint', not {damping!r}")
        h = float(timestep if timestep is not None else self.config.get("simulator", {}).get("physics_dt_s", 0.001))
        g = self.gravity_m_per_s2
        out = [f'<mujoco model="{self.name}">',
               f'  <!-- Generated by tools/hexapod urdf --mjcf from {self.source or "a config"}. -->',
               '  <compiler angle="radian" autolimits="true"/>',
               f'  <option timestep="{_n(h)}" gravity="0 0 {_n(-g)}" integrator={quoteattr(integrator)}/>',
               '  <worldbody>',
               # The robot's geoms collide with the floor only (contype 1 / conaffinity 0 against 0 / 1).
               '    <geom name="floor" type="plane" size="0 0 1" contype="0" conaffinity="1"/>']
        children = {}
        for j in self.joints:
            children.setdefault(j.parent, []).append(j)

        def body_xml(link: Link, indent: str, joint: Joint | None, pos) -> list:
            lines = [f'{indent}<body name="{link.name}" pos="{_v(pos)}">']
            if joint is None:
                lines.append(f'{indent}  <freejoint name="base"/>')
            elif joint.kind == "revolute":
                extra = f' damping="{_n(joint.kd)}"' if damping == "joint" and actuators else ""
                lines.append(f'{indent}  <joint name="{joint.name}" type="hinge" axis="{_v(joint.axis)}" '
                             f'range="{_n(joint.lower)} {_n(joint.upper)}"{extra}/>')
            if link.mass > 0:
                lines.append(f'{indent}  <inertial pos="{_v(link.com)}" mass="{_n(link.mass)}" '
                             f'diaginertia="{_v(link.inertia)}"/>')
            if link.collision is not None:
                half = tuple(0.5 * s for s in link.collision.size)
                lines.append(f'{indent}  <geom name="{link.name}" type="box" size="{_v(half)}" '
                             f'pos="{_v(link.collision.center)}" contype="1" conaffinity="0"/>')
            if link.name.endswith("_foot"):
                lines.append(f'{indent}  <geom name="{link.name}" type="sphere" size="{_n(foot_radius_m)}" '
                             'mass="0" contype="1" conaffinity="0"/>')
                lines.append(f'{indent}  <site name="{link.name}" size="0.002"/>')
            for cj in children.get(link.name, []):
                lines += body_xml(self.link(cj.child), indent + "  ", cj, cj.origin)
            lines.append(f'{indent}</body>')
            return lines

        z0 = self.body_start_z_m + foot_radius_m
        out += body_xml(self.link("body"), "    ", None, (0.0, 0.0, z0))
        out.append('  </worldbody>')
        if actuators:
            out.append('  <actuator>')
            for j in self.revolute_joints:
                out.append(f'    <general name="{j.name}" joint="{j.name}" gaintype="fixed" gainprm="{_n(j.kp)}" '
                           f'biastype="affine" biasprm="0 {_n(-j.kp)} {_n(-j.kd if damping == "actuator" else 0.0)}" '
                           f'forcerange="{_n(-j.effort)} {_n(j.effort)}"/>')
            out.append('  </actuator>')
        qpos = [0.0, 0.0, z0, 1.0, 0.0, 0.0, 0.0] + list(self.stand_q)
        ctrl = list(self.stand_q) if actuators else []
        key = f'    <key name="start" qpos="{_v(qpos)}"'
        key += f' ctrl="{_v(ctrl)}"/>' if ctrl else '/>'
        out += ['  <keyframe>', key, '  </keyframe>', '</mujoco>']
        return "\n".join(out) + "\n"

    def ctrl_from_targets(self, q_cmd, qd_cmd) -> np.ndarray:
        """The MJCF actuators' ctrl for commanded (q, qd) arrays (..., 12): q + kd / kp qd."""
        kp = np.array([j.kp for j in self.revolute_joints])
        kd = np.array([j.kd for j in self.revolute_joints])
        return np.asarray(q_cmd) + np.where(kp > 0, kd / np.where(kp > 0, kp, 1.0), 0.0) * np.asarray(qd_cmd)


# ---------------------------------------------------------------------- helpers
def standing_pose(l1: float, l2: float, height: float):
    """(hip, knee) with the foot straight below the hip at `height` (kinematics.cpp,
    inverseKinematics on the knee-forward branch)."""
    down = height
    d2 = down * down
    d = math.sqrt(d2)
    if d > l1 + l2 + 1e-12 or d < abs(l1 - l2) - 1e-12:
        raise ValueError("robot.stand_height_m: the standing foot is out of the leg's reach")
    cos_knee = min(1.0, max(-1.0, (d2 - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)))
    knee = -math.acos(cos_knee)
    hip = math.atan2(0.0, down) - math.atan2(l2 * math.sin(knee), l1 + l2 * math.cos(knee))
    return hip, knee


def axis_angle_matrix(axis, angle: float) -> np.ndarray:
    x, y, z = (float(a) for a in axis)
    c, s = math.cos(angle), math.sin(angle)
    C = 1.0 - c
    return np.array([[c + x * x * C, x * y * C - z * s, x * z * C + y * s],
                     [y * x * C + z * s, c + y * y * C, y * z * C - x * s],
                     [z * x * C - y * s, z * y * C + x * s, c + z * z * C]])


def quat_to_matrix(quat) -> np.ndarray:
    w, x, y, z = (float(a) for a in quat)
    n = math.sqrt(w * w + x * x + y * y + z * z) or 1.0
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _n(x: float) -> str:
    """A number that reads back to the same double."""
    x = float(x)
    if x == 0.0:
        return "0"
    return repr(x)


def _v(values) -> str:
    return " ".join(_n(v) for v in values)
