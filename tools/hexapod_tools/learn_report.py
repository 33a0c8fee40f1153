"""The figures and the document of `tools/hexapod learn` (docs/learning.md)."""
import shlex
import sys
import time
from pathlib import Path

import numpy as np


def best_so_far(record) -> np.ndarray:
    return np.minimum.accumulate([min(h["costs"]) for h in record["history"]])


def curve_figure(records, path: Path, title=None) -> None:
    """Best cost so far against rollouts, one line per search; with several seeds of a method,
    their mean and the band between the lowest and the highest."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    groups = {}
    for r in records:
        groups.setdefault((r["gait"], r["method"]), []).append(r)
    gaits = sorted({g for g, _ in groups}, key=["tripod", "ripple", "wave"].index)
    fig, axes = plt.subplots(1, len(gaits), figsize=(5.2 * len(gaits), 3.6), squeeze=False)
    colours = {"cma": "tab:blue", "pibb": "tab:orange"}
    names = {"cma": "CMA-ES", "pibb": "PI^BB"}
    for ax, gait in zip(axes[0], gaits):
        for (g, method), rs in sorted(groups.items()):
            if g != gait:
                continue
            n = min(len(r["history"]) for r in rs)
            curves = np.array([best_so_far(r)[:n] for r in rs])
            per_gen = rs[0]["population"] * len(rs[0]["configs"])
            x = np.arange(1, n + 1) * per_gen
            label = f"{names[method]} ({len(rs)} seed{'s' if len(rs) > 1 else ''})"
            ax.plot(x, curves.mean(axis=0), color=colours[method], label=label)
            if len(rs) > 1:
                ax.fill_between(x, curves.min(axis=0), curves.max(axis=0), color=colours[method], alpha=0.2)
        ax.axhline(1.0, color="grey", lw=0.8, ls="--", label="shipped CoT, no penalty")
        if rs[0].get("shipped_cost") is not None:
            ax.axhline(rs[0]["shipped_cost"], color="black", lw=0.8, ls=":", label="the shipped gait's cost")
        ax.set_title(f"{gait}" if title is None else f"{title}: {gait}")
        ax.set_xlabel("rollouts")
        ax.set_ylabel("best cost so far")
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _fmt(x, digits=3):
    return "-" if x is None else f"{x:.{digits}f}"


def check_line(gait, record, check) -> str:
    s, l, env = check["shipped"], check["learned"], check["envelope"]
    if not l.get("ok"):
        return f"{gait}: the learned gait does not walk at the base config ({l.get('reason')})"
    text = (f"{gait} ({record['method']} seed {record['seed']}): cost of transport {l['cot']:.3f} against the "
            f"shipped {s['cot']:.3f} ({100 * (1 - l['cot'] / s['cot']):.0f} % lower), speed {l['speed']:.4f} against "
            f"{s['speed']:.4f} m/s ({100 * (l['speed'] / s['speed'] - 1):+.1f} %), walking bounds "
            f"{'all met' if l['pass_'] else 'missed: ' + ', '.join(l['failed'])}")
    ref = check.get("reference")
    if ref:
        text += "; at the 1 ms reference physics: " + reference_text(ref)
    if env["count"]:
        text += (f"; envelope: {env['learned_passed']}/{env['count']} random configs pass "
                 f"(shipped {env['shipped_passed']}/{env['count']})")
    return text


def reference_text(ref) -> str:
    """The learned gait against the shipped one at the reference physics (final_check)."""
    s, l = ref["shipped"], ref["learned"]
    if not s.get("ok") or not l.get("ok"):
        return "not judged (" + "; ".join(f"{who} {j.get('reason')}" for who, j in (("shipped", s), ("learned", l))
                                          if not j.get("ok")) + ")"
    return (f"cost of transport {l['cot']:.3f} against {s['cot']:.3f} ({100 * (l['cot'] / s['cot'] - 1):+.0f} %), "
            f"speed {100 * (l['speed'] / s['speed'] - 1):+.1f} %, walking bounds "
            + ("all met" if l["pass_"] else "missed: " + ", ".join(l["failed"])))


def command_line(args) -> str:
    parts = ["tools/hexapod", "learn", "--gait", args.gait, "--method", args.method, "--seeds", args.seeds,
             "--generations", str(args.generations), "--population", str(args.population),
             "--sigma", f"{args.sigma:g}", "--duration", f"{args.duration:g}", "--settle", f"{args.settle:g}",
             "--envelope", str(args.envelope), "--envelope-seed", str(args.envelope_seed),
             "--check-count", str(args.check_count), "--backend", args.backend, "--jobs", str(args.jobs)]
    for path in getattr(args, "start_from", None) or []:
        parts += ["--start-from", str(path)]
    if args.library_dir:
        parts += ["--library-dir", str(args.library_dir)]
    for note in getattr(args, "note", None) or []:
        parts += ["--note", note]
    if args.doc:
        parts += ["--doc", str(args.doc)]
    return " ".join(shlex.quote(p) for p in parts)


def write_document(args, results, wall_s) -> None:
    from .sweep import build, git_state, machine
    doc = Path(args.doc)
    figure = doc.parent / "figures" / f"{doc.stem}_curves.png"
    records = list(results.values())
    curve_figure(records, figure)
    m, b, g = machine(), build(), git_state()
    lines = ["# Learning: policy improvement of the gaits' foot paths", "",
             "Written by `tools/hexapod learn` (tools/hexapod_tools/learn.py); do not edit by hand: run the "
             "command below again. What is searched, the cost and the methods: `tools/hexapod learn --help` "
             "and the section *How it learns* below.", "", "```", command_line(args), "```", "",
             f"- date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}",
             f"- machine: {m.get('cpu')}, {m.get('cpus')} CPUs; {args.jobs} rollouts at a time ({args.backend})",
             f"- build: `{b}`", f"- commit: {g.get('commit')}",
             f"- wall time: {wall_s / 60:.1f} min for {len(records)} searches"
             + (" (this invocation, with --resume: finished searches were read from their checkpoints, and the "
                "final checks read back when what they checked is unchanged; each search's own time is not kept)" if args.resume else ""), ""]
    for note in getattr(args, "note", None) or []:
        lines += [note, ""]
    lines += ["## The learned gaits against the shipped ones", "",
              "The best search of each gait, walked 20 s at the base config (judged over t >= 4 s, height and "
              "attitude over the whole run) and across the sweep's 60 seeded random envelope configs (seed 1, "
              "which the learning never saw; a pass meets every walking bound without a fall). The last column "
              "walks both again at the benchmark's 1 ms, rtol 1e-6 reference physics: the search scores the cost "
              "of transport at the config's step, where the step's error is part of it (the explicit PD spring "
              "added 38 % to the ripple's at 5 ms: docs/simulator.md, \"Joint control\").", "",
              "| gait | search | cost of transport: shipped | learned | change | speed: shipped | learned | "
              "walking bounds (learned) | envelope passes: shipped | learned | at the 1 ms reference physics |",
              "|---|---|---|---|---|---|---|---|---|---|---|"]
    for gait in ("tripod", "ripple", "wave"):
        rs = [r for r in records if r["gait"] == gait and r.get("final_check")]
        if not rs:
            continue
        r = rs[0]
        c = r["final_check"]
        s, l, env = c["shipped"], c["learned"], c["envelope"]
        ok = l.get("ok")
        change = f"{100 * (l['cot'] / s['cot'] - 1):+.0f} %" if ok else l.get("reason")
        lines.append(
            f"| {gait} | {r['method']} seed {r['seed']} | {_fmt(s.get('cot'))} | {_fmt(l.get('cot')) if ok else '-'} | "
            f"{change} | {_fmt(s.get('speed'), 4)} | "
            f"{_fmt(l.get('speed'), 4) if ok else '-'} | "
            f"{('all met' if l['pass_'] else 'missed: ' + ', '.join(l['failed'])) if ok else '-'} | "
            f"{env['shipped_passed']} / {env['count']} | {env['learned_passed']} / {env['count']} | "
            f"{reference_text(c['reference']) if c.get('reference') else 'not checked'} |")
    import yaml
    from .learn import PARAMETERS, base_values
    config = yaml.safe_load(Path(args.config).read_text())
    lines += ["", "The learned values (the rest of the foot path is the config's); *start* is where the search "
              "began (the config's values, or those of --start-from):", "",
              "| gait | field | shipped (config) | start | learned |", "|---|---|---|---|---|"]
    for gait in ("tripod", "ripple", "wave"):
        rs = [r for r in records if r["gait"] == gait and r.get("final_check")]
        shipped = dict(zip([p.name for p in PARAMETERS], base_values(config, gait)))
        for r in rs:
            for field, v in r["best"].items():
                lines.append(f"| {gait} | `{field}` | {shipped[field]:g} | {r['start'][field]:g} | {v:g} |")
    lines += ["", "## Every search", "",
              f"![learning curves]({figure.relative_to(doc.parent)})", "",
              "Best cost so far against rollouts: the mean over the seeds, and the band from the lowest to the "
              "highest. 1 is the shipped gait's cost of transport with no penalty; the shipped gait itself costs "
              "more (dotted line), as it sits within 80 % of some of its bounds (lags, touchdowns), where the "
              "penalty starts.", "",
              "| gait | method | seeds | best cost: mean | lowest | highest | rollouts per search | "
              "candidates meeting every bound |", "|---|---|---|---|---|---|---|---|"]
    groups = {}
    for r in records:
        groups.setdefault((r["gait"], r["method"]), []).append(r)
    for (gait, method), rs in groups.items():
        best = [r["best_cost"] for r in rs]
        n = sum(len(h["costs"]) for h in rs[0]["history"]) * len(rs[0]["configs"])
        passed = sum(sum(h["passed"]) for r in rs for h in r["history"])
        total = sum(len(h["passed"]) for r in rs for h in r["history"])
        lines.append(f"| {gait} | {method} | {', '.join(str(r['seed']) for r in rs)} | {np.mean(best):.3f} | "
                     f"{min(best):.3f} | {max(best):.3f} | {n} | {passed} / {total} |")
    lines += ["", HOW_IT_LEARNS]
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text("\n".join(lines) + "\n")
    print(f"learn: wrote {figure}", file=sys.stderr)


HOW_IT_LEARNS = """## How it learns

**The parameter vector** is the shape of one gait's foot path: swing height B, the lift's ramp
and its shape b of I_u(3, b), the touchdown ramp, the landing speed and the surface the lift is
timed on (`tools/hexapod learn --help` gives the ranges). Each candidate's values replace the
config's in that gait's demonstration only (`FootPathRefinement`, gait_library.hpp); ELANFIS fits
the forcing terms again (10 ms) and the in-process rollout walks them. Stride, period and duty
factor stay the config's, so the speed and the gait's timing are the shipped ones.

Why the foot path and not the 180 ELANFIS consequents of a gait: in the shipped tripod the swing
legs take 52 % of the mechanical power (hip 3.4 W and knee 2.4 W of 11.1 W, t >= 4 s of a 12 s
lock-step rollout), and in the ripple 70 % (10.8 of 15.4 W); the foot path's shape sets the swing.
Six named values in physical units keep a gradient-free search to a few hundred rollouts, and a
learned value means the same under every config of the envelope, where the library is trained
again for the changed period, ground or mass.

**The learned library** records the config's inputs as every library does, and after them the
refinement as `refine <gait> <field> <value>` lines. `hexapod-controller --gait-library FILE`
checks the first against the config (and refuses a library trained for another ground or mass,
naming the field) and trains nothing: the forcing terms in the file are the learned ones.

**The cost** of a candidate is the mean over the base config and the `--envelope` random envelope
configs of: its cost of transport over the shipped gait's in the same config; for duty, lags,
touchdowns per cycle, height and attitude, 0 up to 80 % of the walking bound, 1 at the bound and
5 per bound beyond it; the same for the speed against the shipped gait's, from 3 % to 5 %; and 10
for a rollout that errors, stops or falls. The margin keeps the learned gait away from its
bounds, where a changed config would push it over them.

**The methods.** CMA-ES from the `cma` package (the baseline, as the issue asks), and PI^BB
(Stulp & Sigaud 2012), the black-box form of the PI^2 the thesis cites: a Gaussian sample around
the mean, each sample weighted by exp(-10 (J - min J) / (max J - min J)), the mean moved to the
weighted average and the covariance to the weighted scatter about the old mean, with a floor of
0.01 so that it keeps exploring. Both search the unit box that maps onto the ranges.

**Backends.** A local process pool (`--backend pool`, the default) or Ray remote functions
(`--backend ray`: a local cluster, or `--ray-address`). Every random draw is made in the driving
process (CMA-ES: NumPy's global generator, seeded by `cma`'s seed option; PI^BB: its own
generator), and a rollout is deterministic, so the same seeds give the same costs and the same
result on either backend (tests/python/test_learn.py). A checkpoint after each generation keeps
the optimiser and the generator's state; `--resume` goes on from it to the same result as an
uninterrupted search (tested).
"""
