"""`tools/hexapod report LOG`: figures and a summary (summary.json, summary.md) of a logged run.

    summary = build_report("runs/x/hexapod.lcmlog", "runs/x/report")

The numbers come from metrics.gait_metrics, the same call `run` makes for its
own summary. The same log and options give byte-identical summary files.
"""
import json
import math
from pathlib import Path

import numpy as np

from . import constants, logread, metrics

describe = "Figures (PNG) and a summary (summary.json, summary.md) of a log's gait, body, forces and timing."

FIGURES = {
    "gait_diagram.png": "stance of each leg over time (thesis Fig 4.6)",
    "phases.png": "CPG phases and phase lags against leg 1 over time (thesis Fig 4.5)",
    "joints.png": "joint targets against measured joint angles (thesis Fig 4.4)",
    "body.png": "body position, height, roll, pitch and yaw",
    "ground_force.png": "ground reaction force per foot",
    "terrain.png": "body height and the terrain under the feet along x, and each foot's clearance above it",
    "loop_timing.png": "loop timing histograms from the stats channels",
}
LEG_LABELS = [f"{i + 1} {name}" for i, name in enumerate(metrics.LEG_NAMES)]
COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"]


def add_arguments(parser):
    parser.add_argument("log", help="an LCM log, or a run directory holding hexapod.lcmlog")
    parser.add_argument("--out", help="output directory (default: report/ next to the log)")
    parser.add_argument("--config", help="config used for the run (default: config.yaml next to the log, "
                                         "else config/hexapod.yaml)")
    parser.add_argument("--start", type=float, help="window start, simulation time in s (default: first state)")
    parser.add_argument("--end", type=float, help="window end, simulation time in s (default: last state)")
    parser.add_argument("--settle", type=float, default=0.0,
                        help="seconds skipped at the start of each gait segment for its metrics (default 0)")
    from .cli import add_progress_argument
    add_progress_argument(parser)


def _pyplot():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _save(fig, path):
    fig.savefig(path, dpi=100, metadata={"Software": None})
    _pyplot().close(fig)


def _no_data(ax, text):
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")
    ax.set_xticks([])
    ax.set_yticks([])


def _segment_marks(ax, segments, label=False):
    for k, s in enumerate(segments):
        if k:
            ax.axvline(s["t_start_s"], color="0.3", lw=0.8, ls=":")
        if label:
            ax.text((s["t_start_s"] + s["t_end_s"]) / 2, 1.01, s["gait"], transform=ax.get_xaxis_transform(),
                    ha="center", va="bottom", fontsize=9)


def _stance_runs(contact, t):
    """[(start, duration)] of each stance, with the sample times as run edges."""
    c = np.concatenate(([False], contact, [False])).astype(np.int8)
    d = np.diff(c)
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.01
    return [(t[a] - dt / 2, t[b] - t[a] + dt) for a, b in zip(starts, ends)]


def _state_mask(data, window, fig, axes, path):
    """The states inside the window; with none, every panel says so, the
    figure is saved as it is, and None is returned."""
    st = data.state
    t0, t1 = window
    mask = (st.t >= t0) & (st.t <= t1) if len(st) else np.zeros(0, bool)
    if mask.any():
        return mask
    for ax in np.ravel(axes):
        _no_data(ax, "no HEXAPOD_STATE messages in the window")
    _save(fig, path)
    return None


def figure_gait_diagram(path, data, window, segments, period, chatter_s=metrics.CHATTER_S, per_cycle=None,
                        per_cycle_label="touchdowns per cycle"):
    """Stance bars from the raw contact flags (every touchdown drawn, none debounced), a red tick
    on each contact change shorter than chatter_s (a short contact or a short gap in one), and,
    right of each row, the leg's touchdowns per cycle (`per_cycle`, from the metrics)."""
    plt = _pyplot()
    st = data.state
    fig, axes = plt.subplots(2, 1, figsize=(10, 6.5), gridspec_kw={"height_ratios": [1, 1]})
    t0, t1 = window
    mask = _state_mask(data, window, fig, axes, path)
    if mask is None:
        return
    t = st.t[mask]
    contact = np.asarray(st.contact)[mask]
    zoom = (max(t0, t1 - 4 * period), t1)
    chatter = [metrics.chatter_runs(contact[:, leg], t, chatter_s) for leg in range(6)]
    n_chatter = sum(len(c) for c in chatter)
    for ax, (a, b), title in ((axes[0], (t0, t1), "whole window"), (axes[1], zoom, "last four cycles")):
        for leg in range(6):
            row = 5 - leg
            ax.broken_barh(_stance_runs(contact[:, leg], t), (row - 0.4, 0.8), facecolors="0.25")
            mids = [(x0 + x1) / 2 for x0, x1, _ in chatter[leg] if a <= (x0 + x1) / 2 <= b]
            if mids:
                ax.vlines(mids, row - 0.48, row + 0.48, colors="red", lw=1.0, zorder=3)
        ax.set_yticks(range(6))
        ax.set_yticklabels(LEG_LABELS[::-1])
        ax.set_xlim(a, b)
        ax.set_ylim(-0.6, 5.6)
        if per_cycle is not None:
            right = ax.twinx()
            right.set_ylim(ax.get_ylim())
            right.set_yticks(range(6))
            right.set_yticklabels([_fmt(per_cycle[leg], 2) for leg in range(6)][::-1], fontsize=8)
            right.set_ylabel(per_cycle_label, fontsize=8)
        ax.set_title(title, fontsize=9, pad=16)
        _segment_marks(ax, [s for s in segments if s["t_end_s"] > a and s["t_start_s"] < b], label=True)
    axes[1].set_xlabel("simulation time (s)")
    fig.suptitle(f"stance (dark) and swing (light) from the raw contact flags; red: contact changes under "
                 f"{1000 * chatter_s:.0f} ms ({n_chatter} in the window)", fontsize=10)
    # tight_layout cannot place the twin axes of the right-hand labels: a fixed layout.
    fig.subplots_adjust(left=0.08, right=0.89, top=0.87, bottom=0.08, hspace=0.5)
    _save(fig, path)


def _break_wraps(t, y, jump):
    """(t, y) with a NaN inserted wherever y jumps by more than `jump`, so that a wrapped angle
    is not drawn with a vertical line across the plot at each wrap."""
    idx = np.flatnonzero(np.abs(np.diff(y)) > jump) + 1
    return np.insert(t.astype(float), idx, np.nan), np.insert(y.astype(float), idx, np.nan)


def figure_phases(path, data, window, segments, period):
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True)
    cpg = data.cpg
    t0, t1 = window
    ct = metrics.channel_time(data, cpg) if len(cpg) else np.zeros(0)
    mask = (ct >= t0) & (ct <= t1)
    if not mask.any():
        for ax in axes:
            _no_data(ax, "no HEXAPOD_CPG messages in the window")
        _save(fig, path)
        return
    t = ct[mask]
    phase = np.asarray(cpg.phase)[mask]
    lags = metrics.cpg_lags_deg(phase)
    for leg in range(6):
        axes[0].plot(*_break_wraps(t, phase[:, leg], math.pi), color=COLORS[leg], lw=0.8, label=LEG_LABELS[leg])
        axes[1].plot(*_break_wraps(t, lags[:, leg], 180.0), color=COLORS[leg], lw=0.9, label=LEG_LABELS[leg])
    for s in segments:
        expected = metrics.expected_lags_deg(s["gait"]) if s["gait"] in metrics.ALPHA else None
        if expected:
            for leg in range(6):
                axes[1].hlines(expected[leg], s["t_start_s"], s["t_end_s"], colors=COLORS[leg], linestyles="--",
                               lw=0.8, alpha=0.7)
    # Lags from touchdowns, one marker per leg-1 cycle.
    # Lags from the touchdowns that begin the steps, as the metrics take them.
    tds = metrics.step_touchdown_times(data, period, t0, t1)
    starts, td_lags = metrics.touchdown_lags(tds)
    for leg in range(1, 6):
        axes[1].plot(starts, td_lags[:, leg], "o", ms=3, color=COLORS[leg], mfc="none")
    axes[0].set_ylabel("phase (rad)")
    axes[0].set_ylim(0, 2 * math.pi)
    axes[0].legend(ncol=6, fontsize=8, loc="lower center", bbox_to_anchor=(0.5, 1.06))
    axes[1].set_ylabel("lag behind leg 1 (deg)")
    axes[1].set_ylim(-5, 365)
    axes[1].set_yticks(range(0, 361, 60))
    axes[1].set_xlabel("simulation time (s)")
    axes[1].set_title("lines: from CPG phases; circles: from touchdowns; dashed: Table 4.1", fontsize=9)
    for ax in axes:
        _segment_marks(ax, segments, label=ax is axes[0])
    fig.tight_layout()
    _save(fig, path)


def figure_joints(path, data, window, control_period):
    plt = _pyplot()
    fig, axes = plt.subplots(6, 2, figsize=(10, 11), sharex=True)
    st, jt = data.state, data.targets
    t0, t1 = window
    smask = (st.t >= t0) & (st.t <= t1) if len(st) else np.zeros(0, bool)
    tt = metrics.channel_time(data, jt) + control_period if len(jt) else np.zeros(0)
    tmask = (tt >= t0) & (tt <= t1)
    for leg in range(6):
        for k, joint in enumerate(("hip", "knee")):
            ax = axes[leg, k]
            j = 2 * leg + k
            if smask.any():
                ax.plot(st.t[smask], np.asarray(st.q)[smask, j], color="k", lw=0.9, label="measured")
            if tmask.any():
                ax.plot(tt[tmask], np.asarray(jt.q)[tmask, j], color="tab:red", lw=0.8, ls="--", label="target")
            ax.set_ylabel(f"{LEG_LABELS[leg]} {joint}\n(rad)", fontsize=8)
            ax.tick_params(labelsize=8)
    if smask.any() or tmask.any():
        axes[0, 0].legend(fontsize=8, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("simulation time (s)")
    fig.suptitle(f"joint angles: measured, and targets placed at the time they are due (t + {control_period:g} s)",
                 fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def figure_body(path, data, window, segments, stand_height):
    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    st = data.state
    mask = _state_mask(data, window, fig, axes, path)
    if mask is None:
        return
    t = st.t[mask]
    pos = np.asarray(st.body_pos)[mask]
    roll, pitch, yaw = metrics.quat_to_rpy(np.asarray(st.body_quat)[mask])
    axes[0].plot(t, pos[:, 0], label="x (forward)")
    axes[0].plot(t, pos[:, 1], label="y (left)")
    axes[0].set_ylabel("position (m)")
    axes[1].plot(t, pos[:, 2], color="k", label="height z")
    axes[1].axhline(stand_height, color="0.5", ls="--", lw=0.8, label="standing height")
    axes[1].axhline(0.7 * stand_height, color="tab:red", ls=":", lw=0.8, label="70% of standing")
    axes[1].set_ylabel("height (m)")
    axes[2].plot(t, np.degrees(roll), label="roll")
    axes[2].plot(t, np.degrees(pitch), label="pitch")
    axes[2].set_ylabel("attitude (deg)")
    axes[3].plot(t, np.degrees(np.unwrap(yaw)), color="tab:green", label="yaw (heading)")
    axes[3].set_ylabel("heading (deg)")
    axes[3].set_xlabel("simulation time (s)")
    for ax in axes:
        ax.legend(fontsize=8, loc="best")
        _segment_marks(ax, segments, label=ax is axes[0])
    fig.tight_layout()
    _save(fig, path)


def terrain_profile(config, config_file, x, y):
    """The simulator's height function along (x, y) (the pybind11 module's terrain_height), 0 on
    planar terrain; None when the module is not built."""
    if metrics.terrain_kind(config) in metrics.PLANAR_TERRAIN_KINDS:
        return np.zeros(np.shape(x))
    from . import rollout
    try:
        return rollout.terrain_height(config_file, x, y)
    except (SystemExit, ImportError):
        return None


def figure_terrain(path, data, window, config, config_file):
    """The body height and the terrain under each foot against x, the simulator's surface along
    the body's path beneath them, and each foot's clearance above the surface over time."""
    plt = _pyplot()
    fig, axes = plt.subplots(2, 1, figsize=(10, 7.5))
    mask = _state_mask(data, window, fig, axes, path)
    if mask is None:
        return
    st = data.state
    t = st.t[mask]
    pos = np.asarray(st.body_pos)[mask]
    feet = np.asarray(st.foot_pos)[mask]
    height, clearance, source = metrics.terrain_under_feet(data, mask)
    ax = axes[0]
    ax.plot(pos[:, 0], pos[:, 2], color="k", lw=1.2, label="body height z")
    lo, hi = float(min(pos[:, 0].min(), feet[:, :, 0].min())), float(max(pos[:, 0].max(), feet[:, :, 0].max()))
    xs = np.linspace(lo, hi, 400)
    ys = np.interp(xs, pos[:, 0], pos[:, 1]) if np.all(np.diff(pos[:, 0]) > 0) else np.full_like(xs, pos[:, 1].mean())
    profile = terrain_profile(config, config_file, xs, ys)
    if profile is not None:
        ax.plot(xs, profile, color="0.45", lw=1.0, label="terrain under the body's path")
    for leg in range(6):
        ax.plot(feet[:, leg, 0], height[:, leg], ".", ms=2, color=COLORS[leg], label=f"under foot {LEG_LABELS[leg]}")
    kind = (config.get("terrain") or {}).get("kind", "flat")
    ax.set_title(f"terrain: {kind}; under the feet: {source}", fontsize=10)
    ax.set_xlabel("x (m)" + (", in the slope's frame" if kind == "slope" else ""))
    ax.set_ylabel("height (m)")
    ax.legend(fontsize=7, loc="best", ncol=2)
    ax = axes[1]
    for leg in range(6):
        ax.plot(t, clearance[:, leg], lw=0.8, color=COLORS[leg], label=LEG_LABELS[leg])
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set_ylabel("foot clearance above the surface,\nalong its normal (m)")
    ax.set_xlabel("simulation time (s)")
    ax.legend(fontsize=7, loc="upper right", ncol=3)
    fig.tight_layout()
    _save(fig, path)


def figure_ground_force(path, data, window):
    plt = _pyplot()
    fig, axes = plt.subplots(6, 1, figsize=(10, 10), sharex=True)
    st = data.state
    mask = _state_mask(data, window, fig, axes, path)
    if mask is None:
        return
    for leg in range(6):
        ax = axes[leg]
        t = st.t[mask]
        grf = np.asarray(st.grf)[mask, leg]
        ax.plot(t, grf[:, 2], color="k", lw=0.8, label="normal Fz")
        ax.plot(t, np.hypot(grf[:, 0], grf[:, 1]), color="tab:orange", lw=0.8, label="tangential |Fxy|")
        ax.set_ylabel(f"{LEG_LABELS[leg]}\n(N)", fontsize=8)
    axes[0].legend(fontsize=8, loc="upper right")
    axes[-1].set_xlabel("simulation time (s)")
    fig.suptitle("ground reaction force on each foot", fontsize=10)
    fig.tight_layout()
    _save(fig, path)


def loop_timing(channel) -> dict:
    if len(channel) == 0:
        return {"messages": 0}
    us = lambda name: np.asarray(channel.fields[name], dtype=float) / 1000.0  # noqa: E731
    cycles = int(np.sum(channel.cycles))
    return {
        "messages": len(channel),
        "period_us": float(np.median(channel.period_ns)) / 1000.0,
        "cycles": cycles,
        "overruns": int(np.sum(channel.overruns)),
        "missed_cycles": int(np.sum(channel.missed_cycles)),
        "overrun_fraction": (float(np.sum(channel.overruns)) / cycles) if cycles else None,
        "wake_latency_p99_us_max": float(us("wake_latency_p99_ns").max()),
        "wake_latency_max_us": float(us("wake_latency_max_ns").max()),
        "compute_p99_us_max": float(us("compute_p99_ns").max()),
        "compute_max_us": float(us("compute_max_ns").max()),
        "rejected_messages": int(channel.rejected_messages[-1]),
        "wrong_type_messages": int(channel.wrong_type_messages[-1]),
    }


def figure_loop_timing(path, data):
    plt = _pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(10, 6))
    for col, (name, ch) in enumerate((("controller", data.controller_stats), ("simulator", data.sim_stats))):
        for row, (what, fields) in enumerate((
                ("wake latency", ("wake_latency_p50_ns", "wake_latency_p99_ns", "wake_latency_max_ns")),
                ("compute time", ("compute_p50_ns", "compute_p99_ns", "compute_max_ns")))):
            ax = axes[row, col]
            if len(ch) == 0:
                _no_data(ax, f"no {name} stats messages")
                continue
            values = [np.asarray(ch.fields[f], dtype=float) / 1000.0 for f in fields]
            hi = max(float(v.max()) for v in values)
            bins = np.linspace(0.0, hi * 1.05 if hi > 0 else 1.0, 40)
            for v, f in zip(values, fields):
                ax.hist(v, bins=bins, histtype="step", label=f.split("_")[-2])
            s = loop_timing(ch)
            ax.set_title(f"{name}: {what} per ~1 s window ({s['cycles']} cycles, {s['overruns']} overruns, "
                         f"{s['missed_cycles']} missed)", fontsize=8)
            ax.set_xlabel("us")
            ax.set_ylabel("windows")
            ax.legend(fontsize=8)
    fig.tight_layout()
    _save(fig, path)


# ---------------------------------------------------------------- summary

def _fmt(x, digits=3):
    if x is None:
        return "-"
    if isinstance(x, (list, tuple)):
        return ", ".join(_fmt(v, digits) for v in x)
    return f"{x:.{digits}f}"


def _fmt_lags(lags):
    """Lags rounded to whole degrees on the circle: 359.9 shows as 0."""
    if lags is None:
        return "-"
    return ", ".join("-" if v is None else str(int(round(v)) % 360) for v in lags)


def _verdict_cell(verdict) -> str:
    """'pass', or 'FAIL: name value > bound, ...' for a segment judged by metrics.judge_walk."""
    if verdict["pass"]:
        return "pass"
    parts = []
    for c in verdict["checks"]:
        if not c["pass"]:
            parts.append(f"{c['name']} " + ("not measured" if c["value"] is None else
                                            f"{c['value']:.3g} (bound {c['bound']:g})"))
    return "FAIL: " + "; ".join(parts)


def summary_markdown(summary) -> str:
    m = summary["metrics"]
    lines = [f"# Report: {summary['log']}", ""]
    if summary["partial"]:
        lines += [f"**Partial log:** {summary['error']}. The figures and numbers use what was read.", ""]
    lines += [f"Config: `{summary['config']}`. Window: {_fmt(m.get('t_start_s'), 2)} s to "
              f"{_fmt(m.get('t_end_s'), 2)} s of simulation time. Definitions and tolerances: docs/tools.md.", ""]
    lines += ["## Gait segments", "",
              "| | " + " | ".join(f"{s['gait']} {_fmt(s.get('t_start_s'), 1)}-{_fmt(s.get('t_end_s'), 1)} s"
                                 for s in m.get("segments", [])) + " |",
              "|---|" + "---|" * len(m.get("segments", []))]

    def row(name, get):
        cells = []
        for s in m.get("segments", []):
            try:
                cells.append(get(s))
            except (KeyError, TypeError):
                cells.append("-")
        lines.append(f"| {name} | " + " | ".join(cells) + " |")

    row("touchdowns per cycle per leg", lambda s: _fmt(s["touchdowns"]["per_cycle"], 2))
    row("touchdowns / complete cycles per leg",
        lambda s: ", ".join(f"{n}/{c}" for n, c in zip(s["touchdowns"]["per_leg"], s["touchdowns"]["cycles"])))
    row("chatter per leg (changes < chatter time)",
        lambda s: ", ".join(str(n) for n in s["chatter"]["per_leg"]) + f" (< {1000 * s['chatter']['threshold_s']:.0f} ms)")
    row("duty factor per leg", lambda s: _fmt(s["duty_factor"]["per_leg"], 3))
    row("duty factor expected", lambda s: _fmt(s["duty_factor"]["expected"], 3))
    row("lags, touchdowns (deg)", lambda s: _fmt_lags(s["phase_lag_deg"]["touchdown"]))
    row("lags, CPG phases (deg)", lambda s: _fmt_lags(s["phase_lag_deg"]["cpg"]))
    row("lags, Table 4.1 (deg)", lambda s: _fmt_lags(s["phase_lag_deg"]["expected"]))
    row("lag error max, touchdown / CPG (deg)",
        lambda s: f"{_fmt(s['phase_lag_deg']['touchdown_max_error'], 1)} / {_fmt(s['phase_lag_deg']['cpg_max_error'], 1)}")
    row("period, touchdowns / CPG (s)", lambda s: f"{_fmt(s['period_s']['touchdown'])} / {_fmt(s['period_s']['cpg'])}")
    row("forward speed (m/s)", lambda s: _fmt(s["forward_speed_m_s"]))
    row("design speed (m/s)", lambda s: _fmt(s["design_speed_m_s"]))
    row("distance (m)", lambda s: _fmt(s["distance_m"]))
    row("lateral drift (m)", lambda s: _fmt(s["lateral_drift_m"]))
    row("heading drift (deg; deg/m)",
        lambda s: f"{_fmt(s['heading_drift_deg'], 2)}; {_fmt(s['heading_drift_deg_per_m'], 2)}")
    row("body height mean / min / max (m)",
        lambda s: " / ".join(_fmt(s["body_height_m"][k]) for k in ("mean", "min", "max")))
    row("roll mean / min / max (deg)", lambda s: " / ".join(_fmt(s["roll_deg"][k], 2) for k in ("mean", "min", "max")))
    row("pitch mean / min / max (deg)", lambda s: " / ".join(_fmt(s["pitch_deg"][k], 2) for k in ("mean", "min", "max")))
    row("foot slip in stance mean / max (m/s)",
        lambda s: f"{_fmt(s['foot_slip_m_s']['mean'], 4)} / {_fmt(s['foot_slip_m_s']['max'], 4)}")
    row("mechanical cost of transport", lambda s: _fmt(s["cost_of_transport"]))
    row("walking bounds (docs/tools.md)", lambda s: _verdict_cell(metrics.judge_walk(s, m)))
    lines.append("")
    lines += ["## Whole window", "",
              f"- distance {_fmt(m.get('distance_m'))} m, forward speed {_fmt(m.get('forward_speed_m_s'))} m/s, "
              f"lateral drift {_fmt(m.get('lateral_drift_m'))} m, heading drift {_fmt(m.get('heading_drift_deg'), 2)} deg",
              f"- gaits: {', '.join(m.get('gaits', [])) or 'none'}",
              f"- cost of transport {_fmt(m.get('cost_of_transport'))} (mass {_fmt(m.get('mass_kg'), 1)} kg)", ""]
    lines += ["## Messages", "", "| channel | count | first seq | last seq | missing |", "|---|---|---|---|---|"]
    for name, c in summary["channels"].items():
        note = " (unknown channel)" if c.get("unknown") else ""
        lines.append(f"| {name}{note} | {c['count']} | {c.get('first', '-')} | {c.get('last', '-')} | "
                     f"{c.get('missing', '-')} |")
    lines.append("")
    lines += ["## Loop timing", "", "| process | cycles | overruns | missed | wake p99 max (us) | compute p99 max (us) |",
              "|---|---|---|---|---|---|"]
    for name, s in summary["loop_timing"].items():
        if s["messages"]:
            lines.append(f"| {name} | {s['cycles']} | {s['overruns']} | {s['missed_cycles']} | "
                         f"{s['wake_latency_p99_us_max']:.1f} | {s['compute_p99_us_max']:.1f} |")
        else:
            lines.append(f"| {name} | no messages | | | | |")
    lines.append("")
    lines += ["## Figures", ""]
    for name, what in FIGURES.items():
        lines += [f"### {what}", "", f"![{what}]({name})", ""]
    return "\n".join(lines)


def build_report(log_path, out_dir=None, *, config_path=None, t_start=None, t_end=None, settle_s=0.0,
                 progress=False, data=None) -> dict:
    """Reads the log (unless `data` is given), writes every figure and summary.json/summary.md into
    out_dir (default: report/ next to the log), and returns the summary dict."""
    log_path = logread.log_path(log_path)
    out = Path(out_dir) if out_dir else log_path.parent / "report"
    out.mkdir(parents=True, exist_ok=True)
    if data is None:
        data = logread.read_log(log_path, progress=progress)
    config_file = Path(config_path) if config_path else logread.run_config_path(log_path)
    config = logread.load_config(config=config_file)
    cfg = metrics.config_values(config)
    m = metrics.gait_metrics(data, config, t_start, t_end, settle_s=settle_s)

    st = data.state
    if len(st):
        window = (float(st.t[0]) if t_start is None else t_start, float(st.t[-1]) if t_end is None else t_end)
    else:
        window = (0.0, 0.0)
    segments = metrics.gait_segments(data, *window) if len(st) else []
    period = (m.get("period_s") or {}).get("cpg") or cfg["period_s"]
    # The touchdowns per cycle beside each row: the settled segment's when there is one segment
    # (the numbers the summary's table gives), else the whole window's.
    if len(m.get("segments", [])) == 1 and settle_s > 0:
        seg = m["segments"][0]
        per_cycle = (seg.get("touchdowns") or {}).get("per_cycle")
        label = f"touchdowns per cycle\nfrom t = {seg.get('t_start_s', 0.0):.1f} s"
    else:
        per_cycle, label = (m.get("touchdowns") or {}).get("per_cycle"), "touchdowns per cycle\n(whole window)"
    figure_gait_diagram(out / "gait_diagram.png", data, window, segments, period, per_cycle=per_cycle,
                        per_cycle_label=label)
    figure_phases(out / "phases.png", data, window, segments, period)
    figure_joints(out / "joints.png", data, window, 1.0 / cfg["control_rate_hz"])
    figure_body(out / "body.png", data, window, segments, cfg["stand_height_m"])
    figure_ground_force(out / "ground_force.png", data, window)
    figure_terrain(out / "terrain.png", data, window, config, config_file)
    figure_loop_timing(out / "loop_timing.png", data)

    summary = {
        "log": str(log_path),
        "config": str(config_file),
        "partial": data.partial,
        "error": data.error,
        "events": data.events,
        "bytes_read": data.bytes_read,
        "size": data.size,
        "channels": logread.channel_counts(data),
        "loop_timing": {"controller": loop_timing(data.controller_stats), "simulator": loop_timing(data.sim_stats)},
        "metrics": m,
        "figures": list(FIGURES),
    }
    (out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=True) + "\n")
    (out / "summary.md").write_text(summary_markdown(summary))
    return summary


def run(args) -> int:
    summary = build_report(args.log, args.out, config_path=args.config, t_start=args.start, t_end=args.end,
                           settle_s=args.settle, progress=args.progress)
    out = Path(args.out) if args.out else logread.log_path(args.log).parent / "report"
    m = summary["metrics"]
    if summary["partial"]:
        print(f"report: warning: the log is partial ({summary['error']}); reporting what was read")
    print(f"report: {summary['events']} events, gaits {', '.join(m.get('gaits', [])) or 'none'}, "
          f"distance {_fmt(m.get('distance_m'))} m, speed {_fmt(m.get('forward_speed_m_s'))} m/s")
    print(f"report: {out / 'summary.md'}")
    return 0


main = logread.command_main("report", run)
