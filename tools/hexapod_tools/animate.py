"""`tools/hexapod animate LOG --out FILE.gif|mp4`: the robot drawn from its logged states.

Each frame shows the body box (from body_pos and body_quat), each leg as
hip -> knee -> foot from the measured joint angles and the leg kinematics of
common/kinematics.hpp (zero points a link straight down, positive swings the
foot forward), the logged foot positions (filled in contact, hollow in swing),
and the ground reaction force on each foot as a line from the foot. The title
gives the simulation time and the gait. GIF uses Pillow; MP4 needs ffmpeg.

On a slope (`terrain.kind: slope`, docs/terrain.md) the states are in the
slope's frame; the frame is drawn turned into the world's, so the ground
tilts as it does. On steps and heightfields the ground is a surface patch
around the body, its heights from the simulator's own height function (the
pybind11 module's terrain_height, not a copy of its formula), and a cross
marks the terrain under each foot where the log has HEXAPOD_TERRAIN.
"""
import math
from pathlib import Path

import numpy as np

from . import logread, metrics
from .cli import add_progress_argument, progress_bar, progress_enabled

describe = "Draw the robot (body, legs, feet, ground forces) from a log into a GIF or an MP4."

FORCE_SCALE_M_PER_N = 0.004


def add_arguments(parser):
    parser.add_argument("log", help="an LCM log, or a run directory holding hexapod.lcmlog")
    parser.add_argument("--out", required=True, help="output file, .gif or .mp4")
    parser.add_argument("--fps", type=float, default=20.0, help="frames per second of the output (default 20)")
    parser.add_argument("--start", type=float, help="first frame, simulation time in s (default: first state)")
    parser.add_argument("--end", type=float, help="last frame, simulation time in s (default: last state)")
    parser.add_argument("--every", type=int, default=0,
                        help="draw every N-th state (default: so that the animation plays in real time)")
    parser.add_argument("--config", help="config of the run (default: config.yaml next to the log)")
    parser.add_argument("--dpi", type=int, default=80, help="resolution (default 80)")
    add_progress_argument(parser)


def rotation(quat):
    """Body-to-world rotation matrix of a quaternion (w, x, y, z)."""
    w, x, y, z = np.asarray(quat, dtype=float) / (np.linalg.norm(quat) or 1.0)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def slope_to_world(config):
    """The rotation from the simulator's frame to the world's: the identity on flat ground; on a
    slope R = Ry(-pitch) Rx(roll), whose x axis rises by the pitch and y axis by the roll (the
    simulator's convention, simulator/src/sim_model.cpp, slopeGravity)."""
    terrain = config.get("terrain", {"kind": "flat"})
    if terrain.get("kind", "flat") == "flat":
        return np.eye(3)
    p, r = math.radians(terrain["slope_pitch_deg"]), math.radians(terrain["slope_roll_deg"])
    ry = np.array([[math.cos(p), 0.0, -math.sin(p)], [0.0, 1.0, 0.0], [math.sin(p), 0.0, math.cos(p)]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(r), -math.sin(r)], [0.0, math.sin(r), math.cos(r)]])
    return ry @ rx


PATCH_HALF_M = 0.45      # the surface patch's half width around the body
PATCH_SNAP_M = 0.1       # the patch moves in steps of this, so that its heights are computed once per place
PATCH_X_SAMPLES = 91     # 1 cm along x: the steps' risers are 5 mm wide
PATCH_Y_SAMPLES = 31


class TerrainPatch:
    """The terrain's heights on a patch around a point, from the simulator's height function
    (rollout.terrain_height), cached per snapped centre."""

    def __init__(self, config_file):
        self.config_file = str(config_file)
        self._cache = {}

    def around(self, cx, cy):
        key = (round(cx / PATCH_SNAP_M), round(cy / PATCH_SNAP_M))
        if key not in self._cache:
            from . import rollout
            x = key[0] * PATCH_SNAP_M + np.linspace(-PATCH_HALF_M, PATCH_HALF_M, PATCH_X_SAMPLES)
            y = key[1] * PATCH_SNAP_M + np.linspace(-PATCH_HALF_M, PATCH_HALF_M, PATCH_Y_SAMPLES)
            X, Y = np.meshgrid(x, y)
            self._cache[key] = (X, Y, rollout.terrain_height(self.config_file, X, Y))
        return self._cache[key]


class Geometry:
    """The robot's dimensions from the config."""

    def __init__(self, config):
        r = config["robot"]
        self.length, self.width, self.thickness = (r["body"]["length_m"], r["body"]["width_m"],
                                                   r["body"]["thickness_m"])
        self.thigh, self.shank = r["thigh"]["length_m"], r["shank"]["length_m"]
        hx, hy, hz = r["hip_x_m"], r["hip_y_m"], r.get("hip_z_m", 0.0)
        self.hips = np.array([[hx[i % 3], hy if i < 3 else -hy, hz] for i in range(6)])

    def box_edges(self):
        l, w, t = self.length / 2, self.width / 2, self.thickness / 2
        c = np.array([[sx * l, sy * w, sz * t] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        edges = [(a, b) for a in range(8) for b in range(a + 1, 8) if bin(a ^ b).count("1") == 1]
        return c, edges

    def leg_points(self, q):
        """(6, 3, 3): hip, knee and foot of each leg in the body frame, from 12 joint angles."""
        pts = np.zeros((6, 3, 3))
        for leg in range(6):
            hip, knee = q[2 * leg], q[2 * leg + 1]
            h = self.hips[leg]
            k = h + self.thigh * np.array([math.sin(hip), 0.0, -math.cos(hip)])
            f = k + self.shank * np.array([math.sin(hip + knee), 0.0, -math.cos(hip + knee)])
            pts[leg] = (h, k, f)
        return pts


def frame_indices(t, start=None, end=None, every=0, fps=20.0):
    """Indices of the states drawn: those in [start, end], every N-th (N chosen for real time if 0)."""
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return np.zeros(0, dtype=int)
    a = t[0] if start is None else start
    b = t[-1] if end is None else end
    idx = np.flatnonzero((t >= a - 1e-9) & (t <= b + 1e-9))
    if every <= 0:
        dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0 / fps
        every = max(1, int(round(1.0 / (fps * dt))))
    return idx[::every]


def animate(log, out, *, fps=20.0, start=None, end=None, every=0, config_path=None, dpi=80,
            progress=False, data=None) -> int:
    """Writes the animation; returns the number of frames."""
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in (".gif", ".mp4"):
        raise ValueError(f"--out must end in .gif or .mp4, not {out.name!r}")
    if fps <= 0:
        raise ValueError("--fps must be > 0")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    if suffix == ".mp4" and not animation.writers.is_available("ffmpeg"):
        raise RuntimeError("writing MP4 needs ffmpeg, which is not installed (apt-get install ffmpeg); "
                           "or write a .gif")
    log = logread.log_path(log)
    if data is None:
        data = logread.read_log(log, progress=progress)
    config = logread.load_config(log, config_path)
    geom = Geometry(config)
    st = data.state
    frames = frame_indices(st.t, start, end, every, fps)
    if frames.size == 0:
        raise RuntimeError("no states to draw in the chosen window")

    gait_times = gait_values = None
    source = data.targets if len(data.targets) else data.cpg
    if len(source):
        gait_times = metrics.channel_time(data, source)
        gait_values = np.asarray(source.gait, dtype=int)

    def gait_at(t):
        if gait_times is None:
            return "unknown"
        k = int(np.searchsorted(gait_times, t + 1e-9, side="right")) - 1
        return metrics.gait_name(gait_values[max(k, 0)])

    S = slope_to_world(config)
    tilted = not np.array_equal(S, np.eye(3))
    kind = metrics.terrain_kind(config)
    patch = None if kind in metrics.PLANAR_TERRAIN_KINDS else TerrainPatch(
        Path(config_path) if config_path else logread.run_config_path(log))
    # The terrain under each state's feet (NaN where its HEXAPOD_TERRAIN is missing), if the log has any.
    under = metrics.terrain_under_feet(data, np.ones(len(st.t), bool))[0] if len(data.terrain) else None

    fig = plt.figure(figsize=(6.4, 4.8))
    # A terrain patch is drawn first and the robot over it: matplotlib's depth sort of whole
    # artists would put the large surface in front of the legs.
    ax = fig.add_subplot(projection="3d", computed_zorder=patch is None)
    corners, edges = geom.box_edges()
    box_lines = [ax.plot([], [], [], color="0.2", lw=1.5)[0] for _ in edges]
    leg_lines = [ax.plot([], [], [], color="tab:blue", lw=2, marker="o", ms=2)[0] for _ in range(6)]
    feet_on = ax.plot([], [], [], "o", color="k", ms=5, ls="none")[0]
    feet_off = ax.plot([], [], [], "o", mfc="none", mec="k", ms=5, ls="none")[0]
    force_lines = [ax.plot([], [], [], color="tab:red", lw=1.5)[0] for _ in range(6)]
    half = 0.45
    grid = np.linspace(-1.0, 1.0, 11)
    ground = [ax.plot([], [], [], color="0.6" if tilted else "0.85", lw=0.6)[0]
              for _ in range(0 if patch else 2 * grid.size)]
    surface = []  # the patch's Poly3DCollection of the frame drawn last
    marks = ax.plot([], [], [], "x", color="tab:brown", ms=6, mew=1.5, ls="none")[0]
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_zlim(0.0, 0.4)
    ax.set_box_aspect((2 * half, 2 * half, 0.4 + (half if tilted else 0.0)), zoom=1.3)
    fig.subplots_adjust(left=0.0, right=1.0, bottom=0.02, top=0.95)
    ax.view_init(elev=20, azim=-60)
    title = ax.set_title("")

    body_pos = np.asarray(st.body_pos)
    quats = np.asarray(st.body_quat)
    qs = np.asarray(st.q)
    feet = np.asarray(st.foot_pos)
    grf = np.asarray(st.grf)
    contact = np.asarray(st.contact)
    bar = progress_bar(len(frames), "animate", progress_enabled(progress), unit="frames")

    def line3d(line, pts):
        w = np.asarray(pts, dtype=float) @ S.T
        line.set_data_3d(w[:, 0], w[:, 1], w[:, 2])

    def draw(n):
        k = frames[n]
        p, R = body_pos[k], rotation(quats[k])
        world = lambda pts: pts @ R.T + p  # noqa: E731
        c = world(corners)
        for line, (a, b) in zip(box_lines, edges):
            line3d(line, [c[a], c[b]])
        legs = geom.leg_points(qs[k])
        for leg, line in enumerate(leg_lines):
            line3d(line, world(legs[leg]))
        line3d(feet_on, feet[k][contact[k]].reshape(-1, 3))
        line3d(feet_off, feet[k][~contact[k]].reshape(-1, 3))
        for leg, line in enumerate(force_lines):
            line3d(line, [feet[k, leg], feet[k, leg] + FORCE_SCALE_M_PER_N * grf[k, leg]])
        cx, cy = p[0], p[1]
        centre = S @ np.array([cx, cy, 0.0])  # the ground under the body, in the world
        ax.set_xlim(centre[0] - half, centre[0] + half)
        ax.set_ylim(centre[1] - half, centre[1] + half)
        ax.set_zlim(centre[2] - (half if tilted else 0.0), centre[2] + 0.4)
        if patch is None:
            gx = np.round(cx / 0.2) * 0.2 + grid
            gy = np.round(cy / 0.2) * 0.2 + grid
            for i, g in enumerate(gx):
                line3d(ground[i], [[g, gy[0], 0.0], [g, gy[-1], 0.0]])
            for i, g in enumerate(gy):
                line3d(ground[grid.size + i], [[gx[0], g, 0.0], [gx[-1], g, 0.0]])
        else:
            X, Y, Z = patch.around(cx, cy)
            while surface:
                surface.pop().remove()
            surface.append(ax.plot_surface(X, Y, Z, cmap="YlOrBr", vmin=-0.06, vmax=0.06, linewidth=0,
                                           antialiased=False, alpha=0.6, rstride=1, cstride=1, zorder=0))
            ax.set_zlim(min(0.0, float(Z.min())) - 0.02, max(0.0, float(Z.max())) + 0.4)
        if under is not None and np.all(np.isfinite(under[k])):
            line3d(marks, np.column_stack([feet[k, :, :2], under[k]]))
        else:
            line3d(marks, np.zeros((0, 3)))
        slope = (f"    slope {config['terrain']['slope_pitch_deg']:g} / {config['terrain']['slope_roll_deg']:g} deg"
                 if tilted else "" if patch is None else f"    terrain: {kind}")
        title.set_text(f"t = {st.t[k]:6.2f} s    gait: {gait_at(st.t[k])}{slope}")
        bar.update(n + 1 - bar.n)
        return []

    anim = animation.FuncAnimation(fig, draw, frames=len(frames), blit=False)
    writer = animation.PillowWriter(fps=fps) if suffix == ".gif" else animation.FFMpegWriter(fps=fps)
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        anim.save(str(out), writer=writer, dpi=dpi)
    finally:
        bar.close()
        plt.close(fig)
    return len(frames)


def run(args) -> int:
    log = logread.log_path(args.log)
    data = logread.read_log(log, progress=args.progress)
    if data.partial:
        print(f"animate: warning: the log is partial ({data.error}); drawing what was read")
    n = animate(log, args.out, fps=args.fps, start=args.start, end=args.end, every=args.every,
                config_path=args.config, dpi=args.dpi, progress=args.progress, data=data)
    print(f"animate: {n} frames at {args.fps:g} fps: {args.out}")
    return 0


main = logread.command_main("animate", run)
