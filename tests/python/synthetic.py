"""Synthetic logs with known answers, written with the generated types and lcm.EventLog.

`write_log(path, ...)` makes a log of a robot whose every measurable quantity
is set by a parameter: legs follow phases phi_i(t) = 2 pi t / T - lag_i, with
contact while phi_i < 2 pi beta; the body moves at a set velocity with a set
yaw rate, height and attitude oscillations; feet slip at a set speed in
stance; |tau * qd| is the same on every joint. Bounces can be injected (a
contact dropout mid-stance, a touchdown mid-swing, a one-sample blip), and the
CPG channel left out. It returns a `Truth` with the
values the metrics must find, computed from the parameters here and not by the
code under test.
"""
import math
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import lcm
import yaml

import hexapod
from hexapod_tools import constants, paths

DEG = math.pi / 180.0

# Lags of legs 1..6 behind leg 1 (degrees), written out by hand from Table 4.1.
LAGS_DEG = {
    "tripod": [0, 180, 0, 180, 0, 180],
    "ripple": [0, 90, 180, 180, 270, 0],
    "wave": [0, 60, 120, 180, 240, 300],
}
ALPHA = {
    "tripod": [0, math.pi, 0, 0, math.pi, 0],
    "ripple": [0, math.pi / 2, math.pi, 0, math.pi / 2, math.pi],
    "wave": [0, math.pi / 3, 2 * math.pi / 3, 0, math.pi / 3, 2 * math.pi / 3],
}
HIP_X = [0.25, 0.0, -0.25, 0.25, 0.0, -0.25]
HIP_Y = [0.15, 0.15, 0.15, -0.15, -0.15, -0.15]
BASE_UTIME = 1_700_000_000_000_000


@dataclass
class Params:
    duration_s: float = 10.0
    dt_s: float = 0.01
    schedule: list = field(default_factory=lambda: [(0.0, "ripple")])
    period_s: dict = field(default_factory=lambda: {"tripod": 1.0, "ripple": 1.0, "wave": 1.2})
    duty: dict = field(default_factory=lambda: {"tripod": 0.5, "ripple": 0.75, "wave": 5 / 6})
    time_offset_s: float = 0.003        # puts touchdowns between samples
    speed_m_s: float = 0.1
    lateral_m_s: float = 0.004
    yaw_rate_deg_s: float = 0.3
    height_m: float = 0.2
    height_amp_m: float = 0.005
    roll_amp_deg: float = 2.0
    pitch_mean_deg: float = 1.0
    pitch_amp_deg: float = 1.5
    slip_m_s: float = 0.01
    tau_n_m: float = 1.5
    qd_rad_s: float = 0.4
    stride_a_m: float = 0.05
    chatter_leg: int = -1               # a one-sample contact blip mid-swing on this leg, each cycle
    dropout_legs: tuple = ()            # these legs lose contact for dropout_s in the middle of each stance
    dropout_s: float = 0.02
    swing_touch_legs: tuple = ()        # these legs touch down for swing_touch_s in the middle of each swing
    swing_touch_s: float = 0.02
    cpg: bool = True                    # write HEXAPOD_CPG (the metrics then take cycles from the config's period)
    drop_state_seqs: tuple = ()         # state seq numbers to leave out of the log
    unknown_events: int = 3
    stats: bool = True
    controller_clock_offset_s: float = 0.0   # controller t minus simulation t (as in a real-time run)
    terrain: bool = True                # write HEXAPOD_TERRAIN with each state (level ground at terrain_height_m)
    terrain_height_m: float = 0.0


@dataclass
class Truth:
    params: Params
    duty: float
    lags_deg: list
    speed_m_s: float
    lateral_drift_m: float
    heading_drift_deg: float
    distance_m: float
    height_mean_m: float
    height_min_m: float
    height_max_m: float
    roll_max_deg: float
    roll_min_deg: float
    pitch_max_deg: float
    pitch_min_deg: float
    slip_m_s: float
    mean_power_w: float
    cost_of_transport: float
    n_states: int
    # Per leg, of the first gait: touchdowns per cycle (every one, the injected ones included),
    # duty factor (total contact time / time), contact changes shorter than 30 ms per cycle.
    touchdowns_per_cycle: list = None
    duty_per_leg: list = None
    chatter_per_cycle: list = None
    mass_kg: float = 8.0
    g: float = 9.81


def gait_at(schedule, t):
    current = schedule[0]
    for start, gait in schedule:
        if t >= start - 1e-12:
            current = (start, gait)
    return current


def quat_from_rpy(roll, pitch, yaw):
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return [cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy]


def write_config(directory: Path, p: Params) -> Path:
    with open(paths.default_config()) as f:
        config = yaml.safe_load(f)
    config["gait"]["period_s"] = p.period_s[p.schedule[0][1]] if p.schedule[0][1] in p.period_s else 1.0
    config["gait"]["stride_a_m"] = p.stride_a_m
    path = Path(directory) / "config.yaml"
    with open(path, "w") as f:
        yaml.safe_dump(config, f, sort_keys=False)
    return path


def write_log(path, p: Params = None, with_config=True) -> Truth:
    p = p or Params()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    log = lcm.EventLog(str(path), "w", overwrite=True)
    seq = {"state": 0, "targets": 0, "cpg": 0, "cstats": 0, "sstats": 0}
    n_steps = int(round(p.duration_s / p.dt_s))
    last_gait = None
    n_states = 0

    def phases(t):
        start, gait = gait_at(p.schedule, t)
        period = p.period_s[gait]
        tt = t - start + p.time_offset_s
        return gait, period, [(2 * math.pi * tt / period - LAGS_DEG[gait][i] * DEG) % (2 * math.pi)
                              for i in range(6)]

    for k in range(n_steps + 1):
        t = k * p.dt_s
        utime = BASE_UTIME + int(round(t * 1e6))
        gait, period, phi = phases(t)
        beta = p.duty[gait]
        contact = [ph < 2 * math.pi * beta for ph in phi]
        swing_mid = 2 * math.pi * (beta + (1 - beta) / 2)
        if p.chatter_leg >= 0:
            leg = p.chatter_leg
            if abs(phi[leg] - swing_mid) < math.pi * p.dt_s / period:
                contact[leg] = True
        # A window of w seconds around a phase is +-pi w / period of phase wide.
        for leg in p.dropout_legs:
            if abs(phi[leg] - math.pi * beta) < math.pi * p.dropout_s / period:
                contact[leg] = False
        for leg in p.swing_touch_legs:
            if abs(phi[leg] - swing_mid) < math.pi * p.swing_touch_s / period:
                contact[leg] = True
        if gait != last_gait:
            cmd = hexapod.gait_command_t()
            cmd.utime, cmd.gait, cmd.period, cmd.transition_s = utime, gait, period, 0.0
            log.write_event(utime, constants.GAIT_COMMAND, cmd.encode())
            v2 = hexapod.gait_command_v2_t()  # the successor type, on its own channel
            v2.utime, v2.seq, v2.gait, v2.period_s = utime, seq["state"], constants.gait_ids()[gait], period
            v2.stride_scale = 1.0
            log.write_event(utime, constants.GAIT_COMMAND_V2, v2.encode())
            leg = hexapod.leg_command_t()  # a restore of a working leg: a no-op, but on the channel
            leg.utime, leg.seq, leg.leg_index = utime, seq["state"], 1
            leg.action = hexapod.leg_command_t.ACTION_RESTORE
            log.write_event(utime, constants.LEG_COMMAND, leg.encode())
            last_gait = gait

        s = hexapod.robot_state_t()
        s.utime, s.seq, s.t = utime, seq["state"], t
        x, y = p.speed_m_s * t, p.lateral_m_s * t
        w = 2 * math.pi / period
        s.body_pos = [x, y, p.height_m + p.height_amp_m * math.cos(w * t)]
        roll = p.roll_amp_deg * DEG * math.sin(w * t)
        pitch = (p.pitch_mean_deg + p.pitch_amp_deg * math.cos(2 * w * t)) * DEG
        yaw = p.yaw_rate_deg_s * DEG * t
        s.body_quat = quat_from_rpy(roll, pitch, yaw)
        s.body_vel = [p.speed_m_s, p.lateral_m_s, 0.0]
        s.body_omega = [0.0, 0.0, p.yaw_rate_deg_s * DEG]
        q, qd, tau, feet, grf = [], [], [], [], []
        loaded = max(1, sum(contact))
        for i in range(6):
            q += [0.3 * math.cos(phi[i]), -1.0 + 0.3 * math.sin(phi[i])]
            sign_qd = 1.0 if math.sin(phi[i]) >= 0 else -1.0
            sign_tau = 1.0 if math.cos(phi[i]) >= 0 else -1.0
            qd += [sign_qd * p.qd_rad_s] * 2
            tau += [sign_tau * p.tau_n_m] * 2
            since_td = phi[i] / (2 * math.pi) * period        # time since this cycle's touchdown
            t_td = t - since_td
            x_td = p.speed_m_s * t_td + HIP_X[i] + p.stride_a_m
            y_td = p.lateral_m_s * t_td + HIP_Y[i]
            if phi[i] < 2 * math.pi * beta:                  # stance: slipping forward at slip_m_s
                fx, fy, fz = x_td + p.slip_m_s * since_td, y_td, 0.0
            else:                                            # swing: towards the next touchdown
                frac = (phi[i] - 2 * math.pi * beta) / (2 * math.pi * (1 - beta))
                x_lo = x_td + p.slip_m_s * beta * period
                x_next = p.speed_m_s * (t_td + period) + HIP_X[i] + p.stride_a_m
                y_next = p.lateral_m_s * (t_td + period) + HIP_Y[i]
                fx = x_lo + frac * (x_next - x_lo)
                fy = y_td + frac * (y_next - y_td)
                fz = 0.04 * math.sin(math.pi * frac)
            feet.append([fx, fy, fz])
            fzn = 8.0 * 9.81 / loaded if contact[i] else 0.0
            grf.append([0.1 * fzn, 0.0, fzn])
        s.q, s.qd, s.tau, s.foot_pos, s.grf, s.contact = q, qd, tau, feet, grf, contact
        if seq["state"] not in p.drop_state_seqs:
            log.write_event(utime, constants.STATE, s.encode())
            n_states += 1
            if p.terrain:
                tu = hexapod.terrain_under_feet_t()
                tu.utime, tu.seq, tu.t = utime, seq["state"], t
                tu.kind = hexapod.terrain_under_feet_t.KIND_STEPS
                tu.height = [p.terrain_height_m] * 6
                tu.normal = [[0.0, 0.0, 1.0] for _ in range(6)]
                tu.clearance = [f[2] - p.terrain_height_m for f in feet]
                log.write_event(utime, constants.TERRAIN, tu.encode())
        seq["state"] += 1

        jt = hexapod.joint_targets_t()
        _, _, phi_next = phases(t + p.dt_s)
        jt.utime, jt.seq, jt.gait = utime + 200, seq["targets"], constants.gait_ids()[gait]
        jt.t = t + p.controller_clock_offset_s
        jt.q = [v for i in range(6) for v in (0.3 * math.cos(phi_next[i]), -1.0 + 0.3 * math.sin(phi_next[i]))]
        jt.qd = [0.0] * 12
        log.write_event(utime + 200, constants.JOINT_TARGETS, jt.encode())
        seq["targets"] += 1

        if p.cpg:
            c = hexapod.cpg_state_t()
            c.utime, c.seq, c.t = utime + 300, seq["cpg"], t + p.controller_clock_offset_s
            c.phase = phi
            c.alpha = [a % (2 * math.pi) for a in ALPHA[gait]]
            c.omega = [2 * math.pi / period] * 6
            c.gait, c.duty_factor = constants.gait_ids()[gait], beta
            log.write_event(utime + 300, constants.CPG, c.encode())
            seq["cpg"] += 1

        if p.stats and k > 0 and k % int(round(1.0 / p.dt_s)) == 0:
            for key, channel in (("cstats", constants.CONTROLLER_STATS), ("sstats", constants.SIM_STATS)):
                ls = hexapod.loop_stats_t()
                j = seq[key]
                ls.utime, ls.seq, ls.t = utime + 400, j, t
                ls.period_ns, ls.cycles = int(p.dt_s * 1e9), int(round(1.0 / p.dt_s))
                ls.overruns, ls.missed_cycles = j % 2, 0
                ls.wake_latency_p50_ns, ls.wake_latency_p99_ns = 20_000 + 100 * j, 60_000 + 1000 * j
                ls.wake_latency_max_ns = 90_000 + 2000 * j
                ls.compute_p50_ns, ls.compute_p99_ns, ls.compute_max_ns = 50_000, 80_000 + 500 * j, 120_000
                ls.messages_received, ls.watchdog = 100 * (j + 1), 1
                log.write_event(utime + 400, channel, ls.encode())
                seq[key] += 1
        if k < p.unknown_events:
            log.write_event(utime + 500, "SOMETHING_ELSE", bytes(range(k + 10)))
    log.close()
    if with_config:
        write_config(path.parent, p)

    gait = p.schedule[0][1]
    period = p.period_s[gait]
    dx, dy = p.speed_m_s * n_steps * p.dt_s, p.lateral_m_s * n_steps * p.dt_s
    distance = math.hypot(dx, dy)
    duration = n_steps * p.dt_s
    power = 12 * p.tau_n_m * p.qd_rad_s
    # The injected contacts: each window is a whole number of samples wide (dt 10 ms, widths of
    # 10 and 20 ms, centred between samples by time_offset_s), so it lasts exactly its width.
    beta = p.duty[gait]
    touchdowns, duty, chatter = [1.0] * 6, [beta] * 6, [0.0] * 6
    for leg in range(6):
        if leg == p.chatter_leg:
            touchdowns[leg] += 1
            duty[leg] += p.dt_s / period
            chatter[leg] += 1
        if leg in p.dropout_legs:        # the stance split in two: a second touchdown, a short gap
            touchdowns[leg] += 1
            duty[leg] -= p.dropout_s / period
            chatter[leg] += 1
        if leg in p.swing_touch_legs:    # a touchdown in swing, a short contact
            touchdowns[leg] += 1
            duty[leg] += p.swing_touch_s / period
            chatter[leg] += 1
    return Truth(
        params=p, duty=p.duty[gait], lags_deg=LAGS_DEG[gait], speed_m_s=p.speed_m_s,
        lateral_drift_m=dy, heading_drift_deg=p.yaw_rate_deg_s * duration, distance_m=distance,
        height_mean_m=p.height_m, height_min_m=p.height_m - p.height_amp_m,
        height_max_m=p.height_m + p.height_amp_m,
        roll_max_deg=p.roll_amp_deg, roll_min_deg=-p.roll_amp_deg,
        pitch_max_deg=p.pitch_mean_deg + p.pitch_amp_deg, pitch_min_deg=p.pitch_mean_deg - p.pitch_amp_deg,
        slip_m_s=p.slip_m_s, mean_power_w=power,
        cost_of_transport=power / (8.0 * 9.81 * distance / duration), n_states=n_states,
        touchdowns_per_cycle=touchdowns, duty_per_leg=duty, chatter_per_cycle=chatter,
    )


def copy_truncated(src: Path, dst: Path, cut: int) -> Path:
    """dst holds the first `cut` bytes of src."""
    with open(src, "rb") as f:
        data = f.read(cut)
    Path(dst).write_bytes(data)
    return Path(dst)


def copy_run_dir(src_dir: Path, dst_dir: Path) -> Path:
    shutil.copytree(src_dir, dst_dir)
    return Path(dst_dir)
