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
- Every touchdown counts (issue 14): contact is never debounced. Touchdowns per
  cycle, chatter, duty factor (contact time over time) and the step touchdowns
  for the lags are made in `contact_metrics`; `judge_walk` gives the verdict
  against the walking bounds.
"""
import math

import numpy as np

from . import constants


# Table 4.1: the pseudo-phase offsets alpha per leg.
ALPHA = {
    "wave": [0.0, math.pi / 3, 2 * math.pi / 3, 0.0, math.pi / 3, 2 * math.pi / 3],
    "ripple": [0.0, math.pi / 2, math.pi, 0.0, math.pi / 2, math.pi],
    "tripod": [0.0, math.pi, 0.0, 0.0, math.pi, 0.0],
}
RIGHT_SIDE = [0, 0, 0, 1, 1, 1]
LEG_NAMES = ["LF", "LM", "LH", "RF", "RM", "RH"]

DEBOUNCE_S = 0.015   # the old rule, kept for touchdown_times(): runs shorter than this were flipped
# A contact change (a run of contact or of no contact between two edges) shorter than this is
# chatter. 30 ms is three state periods at 100 Hz, so a one- or two-sample blip is caught, and
# under a quarter of the shortest phase a gait in the issue-14 envelope has: wave's swing,
# (1 - 5/6) x 0.7 s = 117 ms (docs/tools.md).
CHATTER_S = 0.030


def gait_name(gait) -> str:
    if isinstance(gait, str):
        if gait not in constants.gait_ids():
            raise ValueError(f"unknown gait {gait!r}; expected one of {sorted(constants.gait_ids())}")
        return gait
    return constants.gait_names().get(int(gait), f"gait{int(gait)}")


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


def contact_runs(contact, t):
    """(starts, ends, interior) of each run of contact: start and end are the edge times
    (midpoints between the samples either side), or the first / last sample's time for a run
    that the window cuts; interior is True where both edges were seen."""
    c = np.asarray(contact, dtype=bool)
    t = np.asarray(t, dtype=float)
    if c.size == 0:
        return np.zeros(0), np.zeros(0), np.zeros(0, bool)
    padded = np.concatenate(([False], c, [False])).astype(np.int8)
    d = np.diff(padded)
    first, last = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1    # sample indices
    starts = np.where(first > 0, (t[np.maximum(first - 1, 0)] + t[first]) / 2.0, t[first])
    ends = np.where(last < c.size - 1, (t[last] + t[np.minimum(last + 1, c.size - 1)]) / 2.0, t[last])
    interior = (first > 0) & (last < c.size - 1)
    return starts, ends, interior


def chatter_runs(contact, t, chatter_s=CHATTER_S):
    """The contact changes shorter than chatter_s: [(start, end, in_contact)] of each interior
    run, of contact (a blip: a touch in swing, a bounce) or of no contact (a dropout in stance),
    whose two edges are both in the window and less than chatter_s apart."""
    c = np.asarray(contact, dtype=bool)
    out = []
    for value, cc in ((True, c), (False, ~c)):
        starts, ends, interior = contact_runs(cc, t)
        for a, b, inside in zip(starts, ends, interior):
            if inside and b - a < chatter_s - 1e-9:
                out.append((float(a), float(b), value))
    return sorted(out)


def _unwrapped_phase_at(data, t):
    """Each leg's CPG phase, unwrapped, at times t: (len(t), 6), or None without CPG messages."""
    cpg = data.cpg
    if len(cpg) < 2:
        return None
    ct = channel_time(data, cpg)
    order = np.argsort(ct, kind="stable")
    ct = ct[order]
    phase = np.unwrap(np.asarray(cpg.phase, dtype=float)[order], axis=0)
    # np.interp wants increasing sample times; a lock-step start repeats its first time.
    keep = np.concatenate(([True], np.diff(ct) > 0))
    ct, phase = ct[keep], np.maximum.accumulate(phase[keep], axis=0)
    if ct.size < 2 or t[-1] < ct[0] or t[0] > ct[-1]:
        return None
    return np.stack([np.interp(t, ct, phase[:, leg]) for leg in range(6)], axis=1)


def leg_cycles(data, t, contact, period_s):
    """Per leg, the boundaries (times, increasing) of its complete cycles inside [t[0], t[-1]].

    A leg's cycle is one turn of its own CPG phase (one commanded step), cut half a turn away
    from the middle of its contact: where the phase is (circular mean of the phase over the
    samples in contact) + pi, i.e. about mid-swing, far from both touchdown and lift-off, so
    jitter of either cannot move a touchdown from one cycle to the next. Without CPG messages
    the phase is 2 pi t / period_s."""
    t = np.asarray(t, dtype=float)
    phase = _unwrapped_phase_at(data, t)
    if phase is None:
        phase = np.repeat((2 * math.pi * (t - t[0]) / period_s)[:, None], 6, axis=1)
    out = []
    for leg in range(6):
        psi = phase[:, leg]
        on = np.asarray(contact[:, leg], dtype=bool)
        centre = math.atan2(np.mean(np.sin(psi[on])), np.mean(np.cos(psi[on]))) if on.any() else 0.0
        cut = centre + math.pi
        lo, hi = psi[0], psi[-1]
        n0, n1 = math.ceil((lo - cut) / (2 * math.pi)), math.floor((hi - cut) / (2 * math.pi))
        if n1 < n0 or hi <= lo:
            out.append(np.zeros(0))
            continue
        levels = cut + 2 * math.pi * np.arange(n0, n1 + 1)
        # The first time the phase reaches each level (psi is non-decreasing).
        idx = np.searchsorted(psi, levels, side="left")
        idx = np.clip(idx, 1, psi.size - 1)
        p0, p1 = psi[idx - 1], psi[idx]
        frac = np.where(p1 > p0, (levels - p0) / np.where(p1 > p0, p1 - p0, 1.0), 0.0)
        times = t[idx - 1] + np.clip(frac, 0.0, 1.0) * (t[idx] - t[idx - 1])
        out.append(np.unique(times))
    return out


def contact_time(contact, t, a, b):
    """Time in contact within [a, b]: each sample stands for the interval between the midpoints
    to its neighbours (half a period past the ends), as the edges are placed."""
    t = np.asarray(t, dtype=float)
    c = np.asarray(contact, dtype=bool)
    if t.size == 0 or b <= a:
        return 0.0
    mid = (t[1:] + t[:-1]) / 2.0
    dt0 = (t[1] - t[0]) / 2.0 if t.size > 1 else 0.0
    dt1 = (t[-1] - t[-2]) / 2.0 if t.size > 1 else 0.0
    lo = np.concatenate(([t[0] - dt0], mid))
    hi = np.concatenate((mid, [t[-1] + dt1]))
    overlap = np.clip(np.minimum(hi, b) - np.maximum(lo, a), 0.0, None)
    return float(np.sum(overlap[c]))


# Terrain kinds the simulator keeps as the plane z = 0 of the states' frame (a slope in its own
# frame): no HEXAPOD_TERRAIN, and nothing to draw but the plane.
PLANAR_TERRAIN_KINDS = ("flat", "slope")


def terrain_kind(config) -> str:
    """A config's terrain.kind (flat where the section is missing: an older run's config)."""
    return (config.get("terrain") or {}).get("kind", "flat")


def terrain_under_feet(data, mask):
    """(height (N, 6), clearance (N, 6), source) under the feet of the masked states: from
    HEXAPOD_TERRAIN, matched to the states by seq, where the log has it; else the plane z = 0 of
    the states' frame (flat ground or a slope, where the simulator sends none)."""
    st = data.state
    feet = np.asarray(st.foot_pos)[mask]
    tr = data.terrain
    if len(tr):
        seq = np.asarray(st.seq)[mask]
        order = np.argsort(tr.seq, kind="stable")
        k = np.clip(np.searchsorted(tr.seq[order], seq), 0, len(tr) - 1)
        k = order[k]
        found = tr.seq[k] == seq
        height = np.where(found[:, None], tr.height[k], np.nan)
        clearance = np.where(found[:, None], tr.clearance[k], np.nan)
        return height, clearance, constants.TERRAIN
    return np.zeros(feet.shape[:2]), feet[:, :, 2], f"the plane z = 0 (no {constants.TERRAIN})"


def refine_touchdowns(starts, t, contact, heights):
    """Touchdown times within the sample: each start (an edge's midpoint between the last
    sample out of contact, k, and the first in it) moved to where the foot's height, carried on
    at its speed over samples k - 1 and k, reaches the ground, clamped to [t_k, t_k+1]. The
    midpoint alone is within dt / 2 (3.6 deg of a 1 s cycle at 100 Hz, a third of the lag bound);
    a foot landing at its speed over the last sample is placed exactly. Only airborne samples
    are used: ODE's foot height at a landing step is the splitting's, not the ground's
    (docs/simulator.md). A start without two airborne samples before it, or a foot not
    descending, keeps its midpoint. heights: the foot's height above the ground plane (the
    states' frame; on a slope its normal)."""
    t = np.asarray(t, dtype=float)
    z = np.asarray(heights, dtype=float)
    c = np.asarray(contact, dtype=bool)
    out = np.array(starts, dtype=float)
    for n, s in enumerate(out):
        k = int(np.searchsorted(t, s)) - 1          # the last sample before the edge
        if k < 1 or k + 1 >= t.size or c[k] or c[k - 1] or not c[k + 1]:
            continue
        dt = t[k] - t[k - 1]
        if dt <= 0.0:
            continue
        speed = (z[k - 1] - z[k]) / dt
        if not (z[k] >= 0.0 and speed > 0.0):
            continue
        out[n] = min(t[k] + z[k] / speed, t[k + 1])
    return out


def step_touchdowns(contact, t, bounds, chatter_s=CHATTER_S, edges=False, heights=None):
    """Per cycle [bounds[k], bounds[k+1]), the touchdown that starts the cycle's longest contact
    (NaN for a cycle in which no contact starts). For this choice only, a gap in contact shorter
    than chatter_s is bridged, so a stance broken by a dropout is one contact that starts at its
    first touchdown; the gap still counts as chatter and the touchdown after it still counts.
    edges=True adds the partial cycles before bounds[0] and after bounds[-1] (first and last),
    where only a contact at least chatter_s long, or one that the window's end cuts, counts.
    heights (the foot's, per sample): the touchdowns are placed within the sample
    (refine_touchdowns); without, at the edges' midpoints."""
    t = np.asarray(t, dtype=float)
    raw = np.asarray(contact, dtype=bool)
    c = raw.copy()
    starts, ends, interior = contact_runs(~c, t)          # runs of no contact
    for a, b, inside in zip(starts, ends, interior):
        if inside and b - a < chatter_s - 1e-9:
            c[(t > a) & (t < b)] = True
    starts, ends, _ = contact_runs(c, t)
    real = starts > t[0] + 1e-12                           # a run the window cuts has no touchdown
    starts, ends = starts[real], ends[real]
    if heights is not None:
        starts = refine_touchdowns(starts, t, raw, heights)
    cells = [(bounds[k], bounds[k + 1], 0.0) for k in range(len(bounds) - 1)]
    if edges:
        if len(bounds) == 0:
            cells = [(t[0], np.inf, chatter_s)]
        else:
            cells = [(t[0], bounds[0], chatter_s)] + cells + [(bounds[-1], np.inf, chatter_s)]
    out = np.full(len(cells), np.nan)
    for k, (a, b, shortest) in enumerate(cells):
        long_enough = (ends - starts >= shortest - 1e-9) | (ends >= t[-1] - 1e-12)
        inside = (starts >= a) & (starts < b) & long_enough
        if inside.any():
            j = np.flatnonzero(inside)[np.argmax((ends - starts)[inside])]
            out[k] = starts[j]
    return out


def contact_metrics(data, t, contact, period_s, chatter_s=CHATTER_S, heights=None):
    """Per leg, over its complete cycles (leg_cycles): every touchdown (each rising edge of the
    raw contact flags, none debounced), the duty factor as total contact time over total time,
    the touchdown that begins each step (step_touchdowns, within the sample where the feet's
    heights (n, 6) are given), and the chatter in the whole window."""
    bounds = leg_cycles(data, t, contact, period_s)
    legs = []
    for leg in range(6):
        c = np.asarray(contact[:, leg], dtype=bool)
        b = bounds[leg]
        td, _ = contact_edges(c, t)
        chatter = chatter_runs(c, t, chatter_s)
        entry = {"cycles": max(len(b) - 1, 0), "touchdowns_in_window": int(td.size),
                 "chatter": chatter}
        if len(b) >= 2:
            entry["touchdowns"] = int(np.count_nonzero((td >= b[0]) & (td < b[-1])))
            entry["duty"] = contact_time(c, t, b[0], b[-1]) / (b[-1] - b[0])
            entry["method"] = "cycles"
        else:
            entry["touchdowns"] = int(td.size)
            entry["duty"] = float(np.mean(c)) if c.size else None
            entry["method"] = "samples" if c.size else "none"
        # Every step's touchdown in the window, the partial cycles at its ends included (for lags).
        entry["steps"] = step_touchdowns(c, t, b, chatter_s, edges=True,
                                         heights=None if heights is None else heights[:, leg])
        legs.append(entry)
    return legs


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
    with t0 <= t <= t1 (default: the whole log), debounced (runs shorter than debounce_s flipped,
    debounce()). The gait metrics no longer debounce (they count every touchdown and take each
    step's from step_touchdowns); this stays for callers that want the debounced edges."""
    t_all, mask = _state_window(data, t0, t1)
    t = t_all[mask]
    if t.size < 2:
        return [np.zeros(0) for _ in range(6)]
    dt = float(np.median(np.diff(t)))
    raw = np.asarray(data.state.contact, dtype=bool)[mask]
    return [contact_edges(debounce(raw[:, leg], dt, debounce_s), t)[0] for leg in range(6)]


def _state_window(data, t0=None, t1=None):
    """(every state's t, the mask of those with t0 <= t <= t1; default: the whole log)."""
    t_all = np.asarray(data.state.t, dtype=float)
    if t_all.size == 0:
        return t_all, np.zeros(0, bool)
    lo = t_all[0] if t0 is None else t0
    hi = t_all[-1] if t1 is None else t1
    return t_all, _in_window(t_all, lo, hi, True)


def contact_window(data, t0=None, t1=None):
    """(t, contact (n, 6) bool) of the states with t0 <= t <= t1 (default: the whole log)."""
    t_all, mask = _state_window(data, t0, t1)
    if t_all.size == 0:
        return t_all, np.zeros((0, 6), bool)
    return t_all[mask], np.asarray(data.state.contact, dtype=bool)[mask]


def step_touchdown_times(data, period_s, t0=None, t1=None, chatter_s=CHATTER_S):
    """Per leg (0..5), the touchdown that begins each step in the window, as the gait metrics
    take them for the lags (contact_metrics, step_touchdowns). period_s: the cycle period used
    only when the log has no CPG messages."""
    t_all, mask = _state_window(data, t0, t1)
    t = t_all[mask]
    if t.size < 2:
        return [np.zeros(0) for _ in range(6)]
    contact = np.asarray(data.state.contact, dtype=bool)[mask]
    # Each foot's height above the surface under it (a slope's plane, or steps and heightfields).
    heights = terrain_under_feet(data, mask)[1]
    legs = contact_metrics(data, t, contact, period_s, chatter_s, heights)
    return [leg["steps"][~np.isnan(leg["steps"])] for leg in legs]


def cpg_lags_deg(phase):
    """(K, 6) lags of each leg against leg 1 from the CPG phases: (phi_1 - phi_i) mod 2 pi, deg."""
    phase = np.asarray(phase, dtype=float).reshape(-1, 6)
    return np.degrees((phase[:, :1] - phase) % (2 * math.pi)) % 360.0


def channel_time(data, channel):
    """A channel's messages on the states' clock (simulation time).

    The channel's own t is used, shifted by the median offset between the two
    clocks measured through the logger's timestamps. It is not shifted when the
    clocks are one: when (nearly) every own t is a state's t and the logger saw
    the message within two state periods of that state, as in lock-step, where
    the controller answers state k with t_k. A slow answer (a loaded machine)
    moves the logger's offset up to two periods there, which must not move the
    times; an offset under half a state period is also taken as zero.
    """
    own = np.asarray(channel.t, dtype=float) if "t" in channel.fields else None
    st = data.state
    if len(st) >= 2 and len(channel) > 0:
        mapped = np.interp(channel.log_utime.astype(float), st.log_utime.astype(float), st.t)
        if own is None:
            return mapped
        offset = float(np.median(mapped - own))
        period = float(np.median(np.diff(st.t)))
        on_state_times = np.isin(own, np.asarray(st.t, dtype=float))
        answered_soon = np.abs(mapped - own) < 2.0 * period
        if np.mean(on_state_times & answered_soon) >= 0.99:
            return own
        return own + offset if abs(offset) >= period / 2.0 else own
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


def _cpg_period(data, t0, t1, closed_end):
    """2 pi / mean CPG omega over the window, or None."""
    cpg = data.cpg
    if not len(cpg):
        return None
    cm = _in_window(channel_time(data, cpg), t0, t1, closed_end)
    if not cm.any():
        return None
    omega = float(np.mean(np.asarray(cpg.omega)[cm]))
    return 2 * math.pi / omega if omega > 0 else None


def window_metrics(data, cfg, t0, t1, gait=None, chatter_s=CHATTER_S, closed_end=True) -> dict:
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
    out["duration_s"] = _f(duration)

    # Contacts: every touchdown, duty factor, chatter, and the touchdown that begins each step.
    raw = np.asarray(st.contact, dtype=bool)[mask]
    cpg_period = _cpg_period(data, t0, t1, closed_end)
    heights = terrain_under_feet(data, mask)[1]  # above the surface under each foot
    legs = contact_metrics(data, t, raw, cpg_period or cfg["period_s"], chatter_s, heights)
    duty = [_f(leg["duty"]) for leg in legs]
    tds = [leg["steps"][~np.isnan(leg["steps"])] for leg in legs]
    expected_duty = cfg["duty_factor"].get(gait) if gait else None
    out["duty_factor"] = {
        "per_leg": duty,
        "mean": _f(np.mean([d for d in duty if d is not None])) if any(d is not None for d in duty) else None,
        "method": [leg["method"] for leg in legs],
        "cycles": [leg["cycles"] for leg in legs],
        "expected": _f(expected_duty),
        "max_error": (_f(max(abs(d - expected_duty) for d in duty)) if expected_duty is not None
                      and all(d is not None for d in duty) else None),
    }
    per_cycle = [_f(leg["touchdowns"] / leg["cycles"]) if leg["cycles"] else None for leg in legs]
    out["touchdowns"] = {
        "per_leg": [leg["touchdowns"] for leg in legs],
        "cycles": [leg["cycles"] for leg in legs],
        "per_cycle": per_cycle,
        "max_per_cycle": _f(max(per_cycle)) if all(x is not None for x in per_cycle) else None,
        "in_window": [leg["touchdowns_in_window"] for leg in legs],
    }
    out["chatter"] = {
        "threshold_s": _f(chatter_s),
        "per_leg": [len(leg["chatter"]) for leg in legs],
        "contacts_per_leg": [sum(1 for c in leg["chatter"] if c[2]) for leg in legs],
        "dropouts_per_leg": [sum(1 for c in leg["chatter"] if not c[2]) for leg in legs],
        "total": sum(len(leg["chatter"]) for leg in legs),
    }

    # Phase lags against leg 1.
    expected = expected_lags_deg(gait) if gait else None
    _, td_lags = touchdown_lags(tds)
    td_mean = [circ_mean_deg(td_lags[~np.isnan(td_lags[:, leg]), leg]) for leg in range(6)]
    cpg = data.cpg
    cpg_mean = [None] * 6
    if len(cpg):
        cm = _in_window(channel_time(data, cpg), t0, t1, closed_end)
        if cm.any():
            lags = cpg_lags_deg(np.asarray(cpg.phase)[cm])
            cpg_mean = [circ_mean_deg(lags[:, leg]) for leg in range(6)]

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
                 chatter_s=CHATTER_S) -> dict:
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
    out = window_metrics(data, cfg, t0, t1, overall_gait, chatter_s)
    out["gaits"] = [s["gait"] for s in segments]
    out["mass_kg"] = cfg["mass_kg"]
    out["segments"] = []
    for k, s in enumerate(segments):
        a = min(s["t_start_s"] + settle_s, s["t_end_s"])
        gait = None if s["gait"] == "unknown" else s["gait"]
        m = window_metrics(data, cfg, a, s["t_end_s"], gait, chatter_s, closed_end=k == len(segments) - 1)
        m["gait"] = s["gait"]
        m["segment_start_s"] = s["t_start_s"]
        out["segments"].append(m)
    return out


# ---------------------------------------------------------------- the walking bounds

# Issue 14's bounds on a walk (issue 6's, plus the touchdowns): docs/tools.md, "Judging a walk".
WALKING_BOUNDS = {
    "duty": 0.05,              # largest |duty factor - the gait's| over the legs
    "lags": 10.0,              # largest touchdown-lag error against Table 4.1, deg
    "speed": 0.15,             # |forward speed / design speed - 1|
    "height": 0.30,            # body sag: 1 - lowest height / standing height (< 0.3: above 70 %)
    "attitude": 10.0,          # largest |roll| or |pitch|, deg
    "touchdowns": 1.05,        # largest touchdowns per cycle over the legs
}
CHECK_NAMES = list(WALKING_BOUNDS)


def _get(d, *keys):
    for k in keys:
        if not isinstance(d, dict) or d.get(k) is None:
            return None
        d = d[k]
    return d


def judge_gait(data, config: dict, gait: str, settle_s: float):
    """A run judged as the sweep and the learning judge it: (gait_metrics with settle_s, the
    settled segment of `gait` or None, its judge_walk verdict or None). The verdict judges height
    and attitude on the whole run (the metrics' top level, which settle_s does not cut)."""
    m = gait_metrics(data, config, settle_s=settle_s)
    settled = next((s for s in m.get("segments", []) if s.get("gait") == gait), None)
    if settled is None or settled.get("error"):
        return m, None, None
    return m, settled, judge_walk(settled, m)


def judge_walk(settled: dict, whole: dict = None, bounds: dict = None) -> dict:
    """Judges a walk against the walking bounds (WALKING_BOUNDS, issue 14).

    `settled` is the metrics of the walk once settled (a segment of gait_metrics with settle_s);
    duty, lags, speed and touchdowns are judged on it. `whole` is the metrics of the whole run
    (start-up included), on which height and attitude are judged as tests/system/test_walking.py
    does; default `settled`. Returns {"pass", "checks": [{"name", "what", "value", "bound",
    "ratio", "pass", "note"}], "failed": [names], "worst": name}: ratio = value / bound (pass
    needs ratio <= 1; height and attitude < 1, strictly, as the tests have it), None where the
    value could not be measured, which fails. "worst" is the failed check furthest over its bound
    (an unmeasured one only if no measured check failed), else the passed one nearest its bound."""
    bounds = dict(WALKING_BOUNDS, **(bounds or {}))
    whole = settled if whole is None else whole
    checks = []

    def check(name, what, value, note="", strict=False):
        bound = bounds[name]
        if value is None:
            checks.append({"name": name, "what": what, "value": None, "bound": bound, "ratio": None,
                           "pass": False, "note": note or "not measured"})
            return
        ratio = float(value) / bound
        ok = ratio < 1.0 if strict else ratio <= 1.0 + 1e-12
        checks.append({"name": name, "what": what, "value": _f(value), "bound": bound, "ratio": _f(ratio),
                       "pass": bool(ok), "note": note})

    duty, expected = _get(settled, "duty_factor", "per_leg"), _get(settled, "duty_factor", "expected")
    if duty and expected is not None and all(d is not None for d in duty):
        errs = [abs(d - expected) for d in duty]
        worst = int(np.argmax(errs))
        check("duty", "largest |duty - expected|", max(errs),
              f"leg {worst + 1}: {duty[worst]:.3f} vs {expected:.3f}")
    else:
        check("duty", "largest |duty - expected|", None, "no duty factor measured (or no gait)")

    err = _get(settled, "phase_lag_deg", "touchdown_max_error")
    lags, exp_lags = _get(settled, "phase_lag_deg", "touchdown"), _get(settled, "phase_lag_deg", "expected")
    note = ""
    if err is not None and lags and exp_lags:
        d = np.abs(circ_diff_deg(lags, exp_lags))
        worst = int(np.argmax(d))
        note = f"leg {worst + 1}: {lags[worst]:.0f} vs {exp_lags[worst]:.0f} deg"
    check("lags", "largest touchdown-lag error (deg)", err, note or "a leg without touchdowns")

    v, vd = settled.get("forward_speed_m_s"), settled.get("design_speed_m_s")
    if v is not None and vd:
        check("speed", "|speed / design - 1|", abs(v / vd - 1.0), f"{v:.3f} vs {vd:.3f} m/s ({v / vd:.2f})")
    else:
        check("speed", "|speed / design - 1|", None, "no speed or design speed")

    frac = _get(whole, "body_height_m", "min_fraction_of_stand")
    check("height", "sag: 1 - min height / standing", None if frac is None else 1.0 - frac,
          "" if frac is None else f"lowest {100 * frac:.0f} % of standing", strict=True)

    roll, pitch = _get(whole, "roll_deg", "max_abs"), _get(whole, "pitch_deg", "max_abs")
    att = None if roll is None or pitch is None else max(roll, pitch)
    check("attitude", "largest |roll| or |pitch| (deg)", att,
          "" if att is None else f"roll {roll:.1f}, pitch {pitch:.1f} deg", strict=True)

    per_cycle = _get(settled, "touchdowns", "per_cycle")
    if per_cycle and all(x is not None for x in per_cycle):
        worst = int(np.argmax(per_cycle))
        check("touchdowns", "largest touchdowns per cycle", max(per_cycle),
              f"leg {worst + 1}: " + " ".join(f"{x:.2f}" for x in per_cycle))
    else:
        check("touchdowns", "largest touchdowns per cycle", None, "a leg without a complete cycle")

    failed = [c["name"] for c in checks if not c["pass"]]
    # The worst: the failed check furthest over its bound; one that could not be measured only
    # when no measured check failed; with every check passed, the one closest to its bound.
    ranked = sorted(checks, key=lambda c: (c["pass"], c["ratio"] is None, -(c["ratio"] or 0.0)))
    return {"pass": not failed, "checks": checks, "failed": failed, "worst": ranked[0]["name"]}
