"""Gait metrics from a decoded log: duty factors, phase lags, speed, drift, attitude, slip, cost.

`gait_metrics(data, config)` is the one entry point; `run`'s summary and the
report both call it, so they print the same numbers. Every definition and its
tolerance is in docs/tools.md ("Gait metrics"). Conventions:

- Legs 0..5 are fore-left, middle-left, hind-left, fore-right, middle-right,
  hind-right (the thesis's legs 1..6). Phase 0 is touchdown, the start of stance.
- The lag of leg i against leg 1 is how much later leg i touches down, as a
  fraction of the cycle, in degrees [0, 360). From the CPG it is
  (phase_1 - phase_i) mod 2 pi: a leg whose phase is behind touches down later.
- Times are simulation time (the states' t). Other channels are put on that
  clock by `channel_time`.
"""
import math

import numpy as np

GAITS = {0: "tripod", 1: "ripple", 2: "wave", 3: "stand"}
GAIT_IDS = {name: num for num, name in GAITS.items()}

# Table 4.1: the pseudo-phase offsets alpha per leg.
ALPHA = {
    "wave": [0.0, math.pi / 3, 2 * math.pi / 3, 0.0, math.pi / 3, 2 * math.pi / 3],
    "ripple": [0.0, math.pi / 2, math.pi, 0.0, math.pi / 2, math.pi],
    "tripod": [0.0, math.pi, 0.0, 0.0, math.pi, 0.0],
}
RIGHT_SIDE = [0, 0, 0, 1, 1, 1]
LEG_NAMES = ["LF", "LM", "LH", "RF", "RM", "RH"]

DEBOUNCE_S = 0.015   # contact runs (on or off) shorter than this are chatter, not steps


def gait_name(gait) -> str:
    if isinstance(gait, str):
        if gait not in GAIT_IDS:
            raise ValueError(f"unknown gait {gait!r}; expected one of {sorted(GAIT_IDS)}")
        return gait
    return GAITS.get(int(gait), f"gait{int(gait)}")


def expected_lags_deg(gait):
    """Lags of legs 1..6 against leg 1 implied by Table 4.1, in degrees [0, 360), or None for
    'stand'. At equilibrium phi'_i = phi'_j on a side, so phi_1 - phi_i = alpha_i - alpha_1,
    and the right side is half a cycle further: lag_i = alpha_i - alpha_1 + pi * right(i)."""
    name = gait_name(gait)
    if name not in ALPHA:
        return None
    alpha = ALPHA[name]
    return [math.degrees((alpha[i] - alpha[0] + math.pi * RIGHT_SIDE[i]) % (2 * math.pi)) % 360.0
            for i in range(6)]


# ---------------------------------------------------------------- small helpers

def _f(x):
    """A JSON-ready float, None for missing or non-finite values."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def circ_mean_deg(angles_deg) -> float:
    """Circular mean in [0, 360); None for no samples."""
    a = np.radians(np.asarray(angles_deg, dtype=float))
    if a.size == 0:
        return None
    m = math.degrees(math.atan2(np.mean(np.sin(a)), np.mean(np.cos(a)))) % 360.0
    return 0.0 if m >= 360.0 - 1e-9 else m


def circ_diff_deg(a, b):
    """a - b wrapped to (-180, 180]."""
    d = (np.asarray(a, dtype=float) - np.asarray(b, dtype=float) + 180.0) % 360.0 - 180.0
    return np.where(d == -180.0, 180.0, d)


def quat_to_rpy(quat):
    """Roll, pitch, yaw (rad, Z-Y-X Euler) of (N, 4) quaternions w, x, y, z, body to world."""
    q = np.asarray(quat, dtype=float).reshape(-1, 4)
    norm = np.linalg.norm(q, axis=1, keepdims=True)
    q = q / np.where(norm > 0, norm, 1.0)
    w, x, y, z = q.T
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def debounce(contact, dt, min_s=DEBOUNCE_S):
    """Contact flags with chatter removed: interior off-runs shorter than min_s are filled,
    then interior on-runs shorter than min_s are dropped. Runs at the ends are kept."""
    c = np.asarray(contact, dtype=bool).copy()
    if min_s <= 0 or c.size < 3 or dt <= 0:
        return c
    for value in (False, True):
        edges = np.flatnonzero(np.diff(c.astype(np.int8))) + 1
        bounds = np.concatenate(([0], edges, [c.size]))
        for k in range(1, len(bounds) - 2):
            a, b = bounds[k], bounds[k + 1]
            if c[a] == value and (b - a) * dt < min_s - 1e-12:
                c[a:b] = not value
    return c


def contact_edges(contact, t):
    """(touchdown times, liftoff times): the midpoints between the samples either side of
    each rising / falling edge of the contact flags."""
    c = np.asarray(contact, dtype=np.int8)
    d = np.diff(c)
    up = np.flatnonzero(d == 1)
    down = np.flatnonzero(d == -1)
    mid = lambda idx: (t[idx] + t[idx + 1]) / 2.0  # noqa: E731
    return mid(up), mid(down)


def leg_duty_factor(contact, t, touchdowns, liftoffs):
    """Stance time over cycle time across the complete cycles (touchdown to touchdown) in the
    window; the fraction of samples in contact if there is not one complete cycle."""
    if len(touchdowns) >= 2:
        stance = 0.0
        for k in range(len(touchdowns) - 1):
            lo = liftoffs[(liftoffs > touchdowns[k]) & (liftoffs < touchdowns[k + 1])]
            stance += (lo[0] if lo.size else touchdowns[k + 1]) - touchdowns[k]
        return stance / (touchdowns[-1] - touchdowns[0]), "cycles", len(touchdowns) - 1
    if len(contact) == 0:
        return None, "none", 0
    return float(np.mean(contact)), "samples", 0


def touchdown_lags(touchdowns_by_leg):
    """Per leg-1 cycle k (touchdown k to k+1), the lag of each leg's first touchdown at or after
    touchdown k, as a fraction of that cycle, in degrees. Returns (cycle start times, (K, 6))."""
    ref = np.asarray(touchdowns_by_leg[0])
    if ref.size < 2:
        return np.zeros(0), np.zeros((0, 6))
    starts = ref[:-1]
    lags = np.full((ref.size - 1, 6), np.nan)
    for k in range(ref.size - 1):
        period = ref[k + 1] - ref[k]
        for leg in range(6):
            td = np.asarray(touchdowns_by_leg[leg])
            j = np.searchsorted(td, ref[k] - 1e-12)
            if j < td.size and td[j] < ref[k + 1] - 1e-12:
                lags[k, leg] = ((td[j] - ref[k]) / period * 360.0) % 360.0
    return starts, lags


def touchdown_times(data, t0=None, t1=None, debounce_s=DEBOUNCE_S):
    """Per leg (0..5), the touchdown times (s, simulation time) in the states' contact flags
    with t0 <= t <= t1 (default: the whole log), debounced and placed as the gait metrics do."""
    st = data.state
    t_all = np.asarray(st.t, dtype=float)
    if t_all.size < 2:
        return [np.zeros(0) for _ in range(6)]
    lo = t_all[0] if t0 is None else t0
    hi = t_all[-1] if t1 is None else t1
    mask = _in_window(t_all, lo, hi, True)
    t = t_all[mask]
    if t.size < 2:
        return [np.zeros(0) for _ in range(6)]
    dt = float(np.median(np.diff(t)))
    raw = np.asarray(st.contact, dtype=bool)[mask]
    return [contact_edges(debounce(raw[:, leg], dt, debounce_s), t)[0] for leg in range(6)]


def cpg_lags_deg(phase):
    """(K, 6) lags of each leg against leg 1 from the CPG phases: (phi_1 - phi_i) mod 2 pi, deg."""
    phase = np.asarray(phase, dtype=float).reshape(-1, 6)
    return np.degrees((phase[:, :1] - phase) % (2 * math.pi)) % 360.0


def channel_time(data, channel):
    """A channel's messages on the states' clock (simulation time).

    The channel's own t is used, shifted by the median offset between the two
    clocks measured through the logger's timestamps; an offset under half a
    state period is taken as zero (the same clock, as in lock-step).
    """
    own = np.asarray(channel.t, dtype=float) if "t" in channel.fields else None
    st = data.state
    if len(st) >= 2 and len(channel) > 0:
        mapped = np.interp(channel.log_utime.astype(float), st.log_utime.astype(float), st.t)
        if own is None:
            return mapped
        offset = float(np.median(mapped - own))
        half_period = float(np.median(np.diff(st.t))) / 2.0
        return own + offset if abs(offset) >= half_period else own
    return own if own is not None else np.zeros(0)


def config_values(config: dict) -> dict:
    """The numbers the metrics need from the config, with the field that was missing if any."""
    try:
        robot, gait = config["robot"], config["gait"]
        mass = robot["body"]["mass_kg"] + 6 * (robot["thigh"]["mass_kg"] + robot["shank"]["mass_kg"])
        return {
            "mass_kg": float(mass),
            "g_m_per_s2": float(config.get("simulator", {}).get("gravity_m_per_s2", 9.81)),
            "stand_height_m": float(robot["stand_height_m"]),
            "stride_a_m": float(gait["stride_a_m"]),
            "period_s": float(gait["period_s"]),
            "duty_factor": {k: float(v) for k, v in gait["duty_factor"].items()},
            "control_rate_hz": float(config.get("controller", {}).get("rate_hz", 100.0)),
        }
    except (KeyError, TypeError) as err:
        raise ValueError(f"config lacks a field the metrics need: {err}") from None


# ---------------------------------------------------------------- segments

def gait_segments(data, t_start=None, t_end=None):
    """Stretches of constant gait, from the targets' gait field (else the CPG's), on the states'
    clock and clipped to the window: [{"gait", "t_start_s", "t_end_s"}]."""
    st = data.state
    if len(st) == 0:
        return []
    t0 = float(st.t[0]) if t_start is None else max(float(t_start), float(st.t[0]))
    t1 = float(st.t[-1]) if t_end is None else min(float(t_end), float(st.t[-1]))
    source = data.targets if len(data.targets) else data.cpg
    if len(source) == 0:
        return [{"gait": "unknown", "t_start_s": t0, "t_end_s": t1}] if t1 > t0 else []
    times = channel_time(data, source)
    gaits = np.asarray(source.gait, dtype=int)
    order = np.argsort(times, kind="stable")
    times, gaits = times[order], gaits[order]
    change = np.flatnonzero(np.diff(gaits)) + 1
    starts = np.concatenate(([0], change))
    segments = []
    for k, s in enumerate(starts):
        a = t0 if k == 0 else float(times[s])
        b = float(times[starts[k + 1]]) if k + 1 < len(starts) else t1
        a, b = max(a, t0), min(b, t1)
        if b > a:
            segments.append({"gait": gait_name(gaits[s]), "t_start_s": a, "t_end_s": b})
    return segments


# ---------------------------------------------------------------- the metrics

def _stats_deg(x_rad):
    d = np.degrees(x_rad)
    return {"mean": _f(d.mean()), "min": _f(d.min()), "max": _f(d.max()), "max_abs": _f(np.abs(d).max())}


def _in_window(t, t0, t1, closed_end):
    return (t >= t0 - 1e-9) & ((t <= t1 + 1e-9) if closed_end else (t < t1 - 1e-9))


def window_metrics(data, cfg, t0, t1, gait=None, debounce_s=DEBOUNCE_S, closed_end=True) -> dict:
    """The metrics over states with t0 <= t <= t1 (t < t1 if not closed_end: a segment that
    another follows ends where the next begins). `cfg` is config_values(config); `gait` (a name)
    sets the expected values (duty factor, lags, design speed)."""
    st = data.state
    t_all = np.asarray(st.t, dtype=float)
    mask = _in_window(t_all, t0, t1, closed_end)
    t = t_all[mask]
    n = int(t.size)
    out = {"gait": gait, "t_start_s": _f(t0), "t_end_s": _f(t1), "samples": n}
    if n < 2:
        out["error"] = "fewer than two states in the window"
        return out
    duration = float(t[-1] - t[0])
    dt = float(np.median(np.diff(t)))
    out["duration_s"] = _f(duration)

    # Contacts: duty factor and touchdowns.
    raw = np.asarray(st.contact, dtype=bool)[mask]
    duty, methods, cycles, tds = [], [], [], []
    for leg in range(6):
        c = debounce(raw[:, leg], dt, debounce_s)
        td, lo = contact_edges(c, t)
        d, method, ncyc = leg_duty_factor(c, t, td, lo)
        duty.append(_f(d))
        methods.append(method)
        cycles.append(ncyc)
        tds.append(td)
    expected_duty = cfg["duty_factor"].get(gait) if gait else None
    out["duty_factor"] = {
        "per_leg": duty,
        "mean": _f(np.mean([d for d in duty if d is not None])) if any(d is not None for d in duty) else None,
        "method": methods,
        "cycles": cycles,
        "expected": _f(expected_duty),
    }

    # Phase lags against leg 1.
    expected = expected_lags_deg(gait) if gait else None
    _, td_lags = touchdown_lags(tds)
    td_mean = [circ_mean_deg(td_lags[~np.isnan(td_lags[:, leg]), leg]) for leg in range(6)]
    cpg = data.cpg
    cpg_mean = [None] * 6
    cpg_period = None
    if len(cpg):
        ct = channel_time(data, cpg)
        cm = _in_window(ct, t0, t1, closed_end)
        if cm.any():
            lags = cpg_lags_deg(np.asarray(cpg.phase)[cm])
            cpg_mean = [circ_mean_deg(lags[:, leg]) for leg in range(6)]
            omega = float(np.mean(np.asarray(cpg.omega)[cm]))
            cpg_period = 2 * math.pi / omega if omega > 0 else None

    def errors(measured):
        if expected is None or any(m is None for m in measured):
            return None
        return _f(np.max(np.abs(circ_diff_deg(measured, expected))))

    out["phase_lag_deg"] = {
        "touchdown": [_f(x) for x in td_mean],
        "cpg": [_f(x) for x in cpg_mean],
        "expected": expected,
        "touchdown_max_error": errors(td_mean),
        "cpg_max_error": errors(cpg_mean),
        "cycles": int(np.sum(~np.isnan(td_lags[:, 0]))) if td_lags.size else 0,
    }
    ref = tds[0]
    out["period_s"] = {
        "touchdown": _f(np.mean(np.diff(ref))) if ref.size >= 2 else None,
        "cpg": _f(cpg_period),
        "config": cfg["period_s"],
    }

    # Body motion.
    pos = np.asarray(st.body_pos, dtype=float)[mask]
    roll, pitch, yaw = quat_to_rpy(np.asarray(st.body_quat)[mask])
    dx, dy = float(pos[-1, 0] - pos[0, 0]), float(pos[-1, 1] - pos[0, 1])
    distance = math.hypot(dx, dy)
    heading = math.degrees(float(np.unwrap(yaw)[-1] - np.unwrap(yaw)[0]))
    out["distance_m"] = _f(distance)
    out["forward_speed_m_s"] = _f(dx / duration) if duration > 0 else None
    out["lateral_drift_m"] = _f(dy)
    out["lateral_drift_m_per_m"] = _f(dy / distance) if distance > 1e-9 else None
    out["heading_drift_deg"] = _f(heading)
    out["heading_drift_deg_per_m"] = _f(abs(heading) / distance) if distance > 1e-9 else None
    period = cpg_period or cfg["period_s"]
    out["design_speed_m_s"] = (_f(2 * cfg["stride_a_m"] / (expected_duty * period))
                               if expected_duty else None)
    z = pos[:, 2]
    out["body_height_m"] = {"mean": _f(z.mean()), "min": _f(z.min()), "max": _f(z.max()),
                            "min_fraction_of_stand": _f(z.min() / cfg["stand_height_m"])}
    out["roll_deg"] = _stats_deg(roll)
    out["pitch_deg"] = _stats_deg(pitch)

    # Foot slip: horizontal foot speed between consecutive samples both in contact.
    feet = np.asarray(st.foot_pos, dtype=float)[mask]            # (n, 6, 3)
    # A lock-step simulator repeats its first state until the controller is up:
    # repeated times carry no motion, so they are left out.
    dts = np.diff(t)
    moved = dts > 0
    step = np.linalg.norm(np.diff(feet[:, :, :2], axis=0)[moved], axis=2) / dts[moved][:, None]
    both = (raw[1:] & raw[:-1])[moved]
    slip = step[both]
    out["foot_slip_m_s"] = {"mean": _f(slip.mean()) if slip.size else None,
                            "max": _f(slip.max()) if slip.size else None,
                            "samples": int(slip.size)}

    # Mechanical cost of transport.
    power = np.sum(np.abs(np.asarray(st.tau)[mask] * np.asarray(st.qd)[mask]), axis=1)
    mean_power = float(np.trapezoid(power, t) / duration)
    speed = distance / duration
    out["mean_mech_power_w"] = _f(mean_power)
    out["cost_of_transport"] = (_f(mean_power / (cfg["mass_kg"] * cfg["g_m_per_s2"] * speed))
                                if speed > 1e-6 else None)
    return out


def gait_metrics(data, config: dict, t_start=None, t_end=None, *, settle_s=0.0,
                 debounce_s=DEBOUNCE_S) -> dict:
    """The metrics over [t_start, t_end] (simulation time; default the whole log), and the same
    per gait segment under "segments". settle_s skips the start of each segment (not of the
    whole window), for measuring a gait once it has settled after a transition."""
    cfg = config_values(config)
    st = data.state
    if len(st) == 0:
        return {"gait": None, "samples": 0, "error": "no states in the log", "segments": []}
    t0 = float(st.t[0]) if t_start is None else float(t_start)
    t1 = float(st.t[-1]) if t_end is None else float(t_end)
    segments = gait_segments(data, t0, t1)
    gaits = {s["gait"] for s in segments}
    overall_gait = gaits.pop() if len(gaits) == 1 else None
    overall_gait = None if overall_gait == "unknown" else overall_gait
    out = window_metrics(data, cfg, t0, t1, overall_gait, debounce_s)
    out["gaits"] = [s["gait"] for s in segments]
    out["mass_kg"] = cfg["mass_kg"]
    out["segments"] = []
    for k, s in enumerate(segments):
        a = min(s["t_start_s"] + settle_s, s["t_end_s"])
        gait = None if s["gait"] == "unknown" else s["gait"]
        m = window_metrics(data, cfg, a, s["t_end_s"], gait, debounce_s, closed_end=k == len(segments) - 1)
        m["gait"] = s["gait"]
        m["segment_start_s"] = s["t_start_s"]
        out["segments"].append(m)
    return out
