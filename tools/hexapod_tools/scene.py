"""The robot as a Foxglove 3-D scene, from each HEXAPOD_STATE: `foxglove.FrameTransform`s for the
body and the links, and a `foxglove.SceneUpdate` with the body, the legs, the feet, the ground
reaction forces and the ground.

Frames (legs 1..6 as in the thesis: fore-left, middle-left, hind-left, fore-right, middle-right,
hind-right), one FrameTransform message each per state on topic /tf:

    world -> body            body_pos, body_quat
    body  -> legN_thigh      the hip mount of config/hexapod.yaml (robot.hip_x_m, hip_y_m, hip_z_m),
                             turned by the hip angle about -y (the leg kinematics of
                             common/kinematics.hpp: zero points the link straight down, positive
                             swings the foot forward); the thigh runs along the frame's -z
    legN_thigh -> legN_shank at (0, 0, -thigh length), turned by the knee angle about -y
    legN_shank -> legN_foot  the logged foot_pos, expressed in the shank frame, and the inverse of
                             the shank's rotation, so the foot frame is parallel to the world

The joint angles (measured q) place the links; the foot frame is placed where the simulator says
the foot is (HEXAPOD_STATE.foot_pos), not where the kinematics would put it, so that the scene
never shows a foot anywhere but at its logged position: composed down the chain, each foot
frame's origin is foot_pos up to rounding (the tests hold it within 1e-9 m). The shank's last
transform absorbs the difference between the ODE bodies and the ideal kinematics.

The SceneUpdate on /scene (one per state; each entity replaces the one of the same id):
`body` (a box of robot.body's size in frame body), `legs` (hip -> knee -> foot lines in world),
`feet` (spheres at foot_pos: green in contact, grey in swing), `ground_forces` (an arrow from each
foot along its ground reaction force, FORCE_SCALE_M_PER_N long per newton; none at zero force)
and `ground` (the flat plane z = 0 under the robot; steps and heightfields are not drawn here
yet: `animate` draws them, and HEXAPOD_TERRAIN carries the height under each foot).

Messages are JSON, with JSON Schemas of Foxglove's well-known types under their names
(`foxglove.FrameTransform`, `foxglove.SceneUpdate`); times are the state's simulation time as
{sec, nsec}. The schemas below carry every field of the Foxglove types (a test checks each name
against the Foxglove SDK's own classes) and every message sets every field.
"""
import math

FORCE_SCALE_M_PER_N = 0.004
FOOT_DIAMETER_M = 0.02
LEG_THICKNESS_M = 0.008
GROUND_SIZE_M = 6.0
GROUND_THICKNESS_M = 0.001

TF_TOPIC = "/tf"
SCENE_TOPIC = "/scene"
FRAME_TRANSFORM = "foxglove.FrameTransform"
SCENE_UPDATE = "foxglove.SceneUpdate"

WORLD, BODY = "world", "body"

BODY_COLOR = {"r": 0.35, "g": 0.45, "b": 0.65, "a": 0.85}
LEG_COLOR = {"r": 0.15, "g": 0.15, "b": 0.15, "a": 1.0}
CONTACT_COLOR = {"r": 0.1, "g": 0.7, "b": 0.2, "a": 1.0}
SWING_COLOR = {"r": 0.6, "g": 0.6, "b": 0.6, "a": 1.0}
FORCE_COLOR = {"r": 0.85, "g": 0.2, "b": 0.1, "a": 1.0}
GROUND_COLOR = {"r": 0.55, "g": 0.5, "b": 0.4, "a": 0.6}


def leg_frame(leg: int, link: str) -> str:
    """Frame name of a link of leg index 0..5 (named 1..6): leg1_thigh, leg1_shank, leg1_foot."""
    return f"leg{leg + 1}_{link}"


# ---- JSON Schemas of the Foxglove types used ------------------------------------------------

NUMBER, INTEGER, BOOLEAN, STRING = ({"type": "number"}, {"type": "integer"}, {"type": "boolean"},
                                    {"type": "string"})

# Foxglove type -> [(field, JSON type or nested type name or [element])]; enums as (name, value) lists.
TYPES = {
    "Time": [("sec", {"type": "integer", "minimum": 0, "maximum": 4294967295}),
             ("nsec", {"type": "integer", "minimum": 0, "maximum": 999999999})],
    "Duration": [("sec", {"type": "integer", "minimum": -2147483648, "maximum": 2147483647}),
                 ("nsec", {"type": "integer", "minimum": 0, "maximum": 999999999})],
    "Vector3": [("x", NUMBER), ("y", NUMBER), ("z", NUMBER)],
    "Point3": [("x", NUMBER), ("y", NUMBER), ("z", NUMBER)],
    "Quaternion": [("x", NUMBER), ("y", NUMBER), ("z", NUMBER), ("w", NUMBER)],
    "Pose": [("position", "Vector3"), ("orientation", "Quaternion")],
    "Color": [("r", NUMBER), ("g", NUMBER), ("b", NUMBER), ("a", NUMBER)],
    "KeyValuePair": [("key", STRING), ("value", STRING)],
    "ArrowPrimitive": [("pose", "Pose"), ("shaft_length", NUMBER), ("shaft_diameter", NUMBER),
                       ("head_length", NUMBER), ("head_diameter", NUMBER), ("color", "Color")],
    "CubePrimitive": [("pose", "Pose"), ("size", "Vector3"), ("color", "Color")],
    "SpherePrimitive": [("pose", "Pose"), ("size", "Vector3"), ("color", "Color")],
    "CylinderPrimitive": [("pose", "Pose"), ("size", "Vector3"), ("bottom_scale", NUMBER),
                          ("top_scale", NUMBER), ("color", "Color")],
    "LinePrimitive": [("type", [("LINE_STRIP", 0), ("LINE_LOOP", 1), ("LINE_LIST", 2)]), ("pose", "Pose"),
                      ("thickness", NUMBER), ("scale_invariant", BOOLEAN), ("points", ["Point3"]),
                      ("color", "Color"), ("colors", ["Color"]), ("indices", [{"type": "integer", "minimum": 0}])],
    "TriangleListPrimitive": [("pose", "Pose"), ("points", ["Point3"]), ("color", "Color"),
                              ("colors", ["Color"]), ("indices", [{"type": "integer", "minimum": 0}])],
    "TextPrimitive": [("pose", "Pose"), ("billboard", BOOLEAN), ("font_size", NUMBER),
                      ("scale_invariant", BOOLEAN), ("color", "Color"), ("text", STRING)],
    "ModelPrimitive": [("pose", "Pose"), ("scale", "Vector3"), ("color", "Color"), ("override_color", BOOLEAN),
                       ("url", STRING), ("media_type", STRING),
                       ("data", {"type": "string", "contentEncoding": "base64"})],
    "SceneEntity": [("timestamp", "Time"), ("frame_id", STRING), ("id", STRING), ("lifetime", "Duration"),
                    ("frame_locked", BOOLEAN), ("metadata", ["KeyValuePair"]), ("arrows", ["ArrowPrimitive"]),
                    ("cubes", ["CubePrimitive"]), ("spheres", ["SpherePrimitive"]),
                    ("cylinders", ["CylinderPrimitive"]), ("lines", ["LinePrimitive"]),
                    ("triangles", ["TriangleListPrimitive"]), ("texts", ["TextPrimitive"]),
                    ("models", ["ModelPrimitive"])],
    "SceneEntityDeletion": [("timestamp", "Time"), ("type", [("MATCHING_ID", 0), ("ALL", 1)]), ("id", STRING)],
    "SceneUpdate": [("deletions", ["SceneEntityDeletion"]), ("entities", ["SceneEntity"])],
    "FrameTransform": [("timestamp", "Time"), ("parent_frame_id", STRING), ("child_frame_id", STRING),
                       ("translation", "Vector3"), ("rotation", "Quaternion")],
}


def _node(spec):
    if isinstance(spec, dict):
        return dict(spec)
    if isinstance(spec, str):
        return type_schema(spec, root=False)
    if isinstance(spec, list) and spec and isinstance(spec[0], tuple):   # an enum
        return {"type": "integer", "oneOf": [{"title": name, "const": value} for name, value in spec]}
    (element,) = spec
    return {"type": "array", "items": _node(element)}


def type_schema(name: str, root=True) -> dict:
    """The JSON Schema of Foxglove type `name` (every field required, no others)."""
    fields = TYPES[name]
    out = {"type": "object", "title": f"foxglove.{name}",
           "properties": {f: _node(spec) for f, spec in fields},
           "required": [f for f, _ in fields], "additionalProperties": False}
    if root:
        out = {"$schema": "https://json-schema.org/draft/2020-12/schema", **out}
    return out


# ---- quaternions (w, x, y, z), rotations of vectors -------------------------------------------

def qmul(a, b):
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def qconj(q):
    return (q[0], -q[1], -q[2], -q[3])


def qnormalize(q):
    n = math.sqrt(sum(c * c for c in q))
    return tuple(c / n for c in q) if n > 0 else (1.0, 0.0, 0.0, 0.0)


def qrotate(q, v):
    """q v q* for a unit quaternion q."""
    w, x, y, z = q
    vx, vy, vz = v
    # t = 2 (q_vec x v); v' = v + w t + q_vec x t
    tx, ty, tz = 2 * (y * vz - z * vy), 2 * (z * vx - x * vz), 2 * (x * vy - y * vx)
    return (vx + w * tx + (y * tz - z * ty),
            vy + w * ty + (z * tx - x * tz),
            vz + w * tz + (x * ty - y * tx))


def about_minus_y(angle):
    """The rotation by `angle` about -y: a positive joint angle swings the link's end forward."""
    return (math.cos(angle / 2), 0.0, -math.sin(angle / 2), 0.0)


def _add(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def time_json(t_ns: int) -> dict:
    return {"sec": int(t_ns // 1_000_000_000), "nsec": int(t_ns % 1_000_000_000)}


def _vec(v):
    return {"x": float(v[0]), "y": float(v[1]), "z": float(v[2])}


def _quat(q):
    return {"x": float(q[1]), "y": float(q[2]), "z": float(q[3]), "w": float(q[0])}


def _pose(position=(0.0, 0.0, 0.0), orientation=(1.0, 0.0, 0.0, 0.0)):
    return {"position": _vec(position), "orientation": _quat(orientation)}


def _entity(t_ns, frame_id, entity_id, **primitives):
    out = {"timestamp": time_json(t_ns), "frame_id": frame_id, "id": entity_id,
           "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": []}
    for kind in ("arrows", "cubes", "spheres", "cylinders", "lines", "triangles", "texts", "models"):
        out[kind] = primitives.get(kind, [])
    return out


def _x_to(direction):
    """The unit quaternion turning +x onto the unit vector `direction`."""
    dx, dy, dz = direction
    if dx < -1 + 1e-12:
        return (0.0, 0.0, 0.0, 1.0)
    return qnormalize((1.0 + dx, 0.0, -dz, dy))


class Scene:
    """Builds the scene messages of one state from the robot's geometry (the run's config)."""

    def __init__(self, config):
        r = config["robot"]
        self.body_size = (r["body"]["length_m"], r["body"]["width_m"], r["body"]["thickness_m"])
        self.thigh, self.shank = float(r["thigh"]["length_m"]), float(r["shank"]["length_m"])
        hx, hy, hz = r["hip_x_m"], r["hip_y_m"], r.get("hip_z_m", 0.0)
        self.hips = [(float(hx[i % 3]), float(hy if i < 3 else -hy), float(hz)) for i in range(6)]

    def poses(self, state):
        """World poses of the frames: {frame: (position, unit quaternion w,x,y,z)} and the
        transforms [(parent, child, translation, rotation)], from one robot_state_t."""
        pb = tuple(float(v) for v in state.body_pos)
        qb = qnormalize(tuple(float(v) for v in state.body_quat))
        q = [float(v) for v in state.q]
        transforms = [(WORLD, BODY, pb, qb)]
        world = {BODY: (pb, qb)}
        for leg in range(6):
            qh, qk = about_minus_y(q[2 * leg]), about_minus_y(q[2 * leg + 1])
            thigh_p = _add(pb, qrotate(qb, self.hips[leg]))
            thigh_q = qmul(qb, qh)
            knee_offset = (0.0, 0.0, -self.thigh)
            shank_p = _add(thigh_p, qrotate(thigh_q, knee_offset))
            shank_q = qmul(thigh_q, qk)
            foot = tuple(float(v) for v in state.foot_pos[leg])
            inv = qconj(shank_q)
            foot_t = qrotate(inv, _sub(foot, shank_p))
            names = [leg_frame(leg, k) for k in ("thigh", "shank", "foot")]
            transforms += [(BODY, names[0], self.hips[leg], qh),
                           (names[0], names[1], knee_offset, qk),
                           (names[1], names[2], foot_t, inv)]
            world[names[0]] = (thigh_p, thigh_q)
            world[names[1]] = (shank_p, shank_q)
            world[names[2]] = (foot, (1.0, 0.0, 0.0, 0.0))
        return world, transforms

    def frame_transforms(self, state, t_ns, transforms=None) -> list:
        """The FrameTransform messages (JSON dicts) of one state."""
        if transforms is None:
            _, transforms = self.poses(state)
        stamp = time_json(t_ns)
        return [{"timestamp": stamp, "parent_frame_id": parent, "child_frame_id": child,
                 "translation": _vec(t), "rotation": _quat(r)} for parent, child, t, r in transforms]

    def scene_update(self, state, t_ns, world=None) -> dict:
        """The SceneUpdate message (a JSON dict) of one state."""
        if world is None:
            world, _ = self.poses(state)
        pb = world[BODY][0]
        lines, spheres, arrows = [], [], []
        for leg in range(6):
            hip = world[leg_frame(leg, "thigh")][0]
            knee = world[leg_frame(leg, "shank")][0]
            foot = world[leg_frame(leg, "foot")][0]
            lines.append({"type": 0, "pose": _pose(), "thickness": LEG_THICKNESS_M, "scale_invariant": False,
                          "points": [_vec(hip), _vec(knee), _vec(foot)], "color": LEG_COLOR,
                          "colors": [], "indices": []})
            spheres.append({"pose": _pose(foot), "size": _vec((FOOT_DIAMETER_M,) * 3),
                            "color": CONTACT_COLOR if state.contact[leg] else SWING_COLOR})
            f = tuple(float(v) for v in state.grf[leg])
            magnitude = math.sqrt(f[0] ** 2 + f[1] ** 2 + f[2] ** 2)
            if magnitude > 1e-9 and math.isfinite(magnitude):
                length = magnitude * FORCE_SCALE_M_PER_N
                arrows.append({"pose": _pose(foot, _x_to(tuple(c / magnitude for c in f))),
                               "shaft_length": 0.8 * length, "shaft_diameter": 0.006,
                               "head_length": 0.2 * length, "head_diameter": 0.014, "color": FORCE_COLOR})
        entities = [
            _entity(t_ns, BODY, "body", cubes=[{"pose": _pose(), "size": _vec(self.body_size), "color": BODY_COLOR}]),
            _entity(t_ns, WORLD, "legs", lines=lines),
            _entity(t_ns, WORLD, "feet", spheres=spheres),
            _entity(t_ns, WORLD, "ground_forces", arrows=arrows),
            _entity(t_ns, WORLD, "ground", cubes=[{
                "pose": _pose((pb[0], pb[1], -GROUND_THICKNESS_M / 2)),
                "size": _vec((GROUND_SIZE_M, GROUND_SIZE_M, GROUND_THICKNESS_M)), "color": GROUND_COLOR}]),
        ]
        return {"deletions": [], "entities": entities}

    def messages(self, state, t_ns):
        """(FrameTransform dicts, SceneUpdate dict) of one state."""
        world, transforms = self.poses(state)
        return self.frame_transforms(state, t_ns, transforms), self.scene_update(state, t_ns, world)
