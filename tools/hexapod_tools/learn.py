"""`tools/hexapod learn`: policy improvement of a gait's DMPs from in-process rollouts (issue 16).

The parameter vector is the gait's foot-path shape (PARAMETERS): the demonstration the DMPs are
trained from, refined per gait (FootPathRefinement, gait_library.hpp) and re-fitted by ELANFIS for
every candidate. Why these and not the 180 ELANFIS consequents of a gait: the swing, which the
foot path's shape sets, takes 52 % of the tripod's mechanical power and 70 % of the ripple's
(docs/learning.md); six named, bounded values in physical units keep a gradient-free search to
hundreds of rollouts, and a learned value means the same thing under every config of the
envelope, where the library is trained again (the period and the ground change the consequents).

Methods: CMA-ES from the `cma` package, the baseline; PI^BB (Stulp & Sigaud 2012), the
black-box form of the PI^2 the thesis cites (chapter 1), written here because no maintained
package implements it (`cma` has no reward-weighted averaging; dmpbbo is not on PyPI).
"""
import argparse
import concurrent.futures
import json
import math
import os
import pickle
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import constants, metrics, paths
from .bench import REFERENCE_EDITS
from .cli import add_progress_argument, command_main, progress_bar, progress_enabled

describe = ("Improve a gait's foot path by policy search over in-process rollouts (CMA-ES or PI^BB), "
            "and write the learned gait library.")

GAITS = ("tripod", "ripple", "wave")
METHODS = ("cma", "pibb")
BACKENDS = ("pool", "ray")


@dataclass(frozen=True)
class Parameter:
    name: str          # config path (a FootPathRefinement field)
    low: float
    high: float
    integer: bool = False
    unit: str = ""

    def value(self, unit_value: float):
        v = self.low + (self.high - self.low) * min(1.0, max(0.0, float(unit_value)))
        return int(round(v)) if self.integer else float(round(v, 6))

    def unit_of(self, value: float) -> float:
        return (float(value) - self.low) / (self.high - self.low)


# The searched box. Its ends are what the foot path can do, not a guess at the answer: the
# swing height from a 2 cm ground clearance to the stride A, the ramps from a tenth to a third
# of the cycle, b of I_u(3, b) from the quintic smoothstep (3) to a quick lift (10), the landing
# from 3 to 20 cm/s, and the lift surface from a fifth of the static sinkage to above it.
PARAMETERS = (
    Parameter("gait.swing_height_b_m", 0.02, 0.06, unit="m"),
    Parameter("gait.foot_path.lift_ramp_cycle_fraction", 0.08, 0.35),
    Parameter("gait.foot_path.lift_shape_b", 3, 10, integer=True),
    Parameter("gait.foot_path.touchdown_ramp_cycle_fraction", 0.08, 0.30),
    Parameter("gait.foot_path.landing_speed_m_per_s", 0.03, 0.20, unit="m/s"),
    Parameter("gait.foot_path.surface_offset_fraction", 0.2, 1.2),
)

# The cost (docs/learning.md): the cost of transport against the shipped gait's in the same
# config, plus a penalty per walking bound that rises from 0 at 80 % of the bound to 1 at the
# bound and by 5 per bound beyond it, so that a candidate keeps a margin; speed must stay within
# 5 % of the shipped gait's (the same hinge, from 3 % to 5 %). A rollout that errors, stops or
# falls costs FAIL_COST plus the share of the run it did not reach.
PENALISED = ("duty", "lags", "touchdowns", "height", "attitude")
MARGIN = 0.8
SPEED_MARGIN, SPEED_BOUND = 0.03, 0.05
FAIL_COST = 10.0


def hinge(ratio: float, margin: float = MARGIN) -> float:
    return max(0.0, ratio - margin) / (1.0 - margin) + 5.0 * max(0.0, ratio - 1.0)


# ------------------------------------------------------------------ one rollout, judged

_MODULE = None
_CONFIGS = {}


def evaluate(task: dict) -> dict:
    """One rollout of task["gait"] in task["config"] with the refinement task["refine"], judged
    over t >= settle. Runs in a worker (process pool or Ray): returns plain data, never raises."""
    global _MODULE
    import yaml
    from . import rollout as in_process
    if _MODULE is None:
        _MODULE = paths.rollout_module()
    config_path = task["config"]
    if config_path not in _CONFIGS:
        _CONFIGS[config_path] = yaml.safe_load(Path(config_path).read_text())
    config = _CONFIGS[config_path]
    gait, duration = task["gait"], float(task["duration"])
    out = {"ok": False, "reason": "", "t_reached_s": 0.0}
    try:
        result = _MODULE.rollout(config=config_path, gait=gait, duration_s=duration,
                                 refine={gait: task["refine"]} if task["refine"] else None)
    except ValueError as err:
        out["reason"] = f"refused: {err}"
        return out
    data = in_process.log_data(result)
    times = data.channels[constants.STATE].fields.get("t")
    out["t_reached_s"] = float(times[-1]) if times is not None and len(times) else 0.0
    if not result["completed"]:
        out["reason"] = f"stopped: {result['stopped']}"
        return out
    if result["fell"]:
        out["reason"] = "fell"
        return out
    _, settled, verdict = metrics.judge_gait(data, config, gait, float(task["settle"]))
    if settled is None or settled.get("cost_of_transport") is None:
        out["reason"] = "nothing to judge"
        return out
    out.update(ok=True, pass_=bool(verdict["pass"]), failed=verdict["failed"],
               ratios={c["name"]: c["ratio"] for c in verdict["checks"]},
               cot=float(settled["cost_of_transport"]), speed=float(settled["forward_speed_m_s"]),
               touchdowns=settled["touchdowns"]["per_cycle"])
    return out


def cost(judged: dict, reference: dict, duration: float, transport: bool = True) -> float:
    """The cost of one rollout against the shipped gait's in the same config (module docstring);
    without `transport`, its penalties alone (--envelope-cost bounds, on an envelope config)."""
    if not judged["ok"]:
        return FAIL_COST + (1.0 - min(1.0, judged["t_reached_s"] / duration))
    total = judged["cot"] / reference["cot"] if transport else 0.0
    for name in PENALISED:
        ratio = judged["ratios"].get(name)
        total += FAIL_COST if ratio is None else hinge(ratio)
    speed_error = abs(judged["speed"] / reference["speed"] - 1.0)
    total += hinge(speed_error / SPEED_BOUND, SPEED_MARGIN / SPEED_BOUND)
    return float(total)


def candidate_cost(judged: list, names: list, references: dict, duration: float, envelope_cost="all") -> float:
    """A candidate's cost from its rollouts in the configs `names` (the base first): "all", the
    mean of their costs; "bounds", the base's cost of transport ratio plus the mean of every
    config's penalties (module docstring, --envelope-cost)."""
    if envelope_cost == "bounds":
        base = judged[0]
        transport = base["cot"] / references[names[0]]["cot"] if base["ok"] else 0.0
        return transport + float(np.mean([cost(j, references[n], duration, transport=False)
                                          for j, n in zip(judged, names)]))
    return float(np.mean([cost(j, references[n], duration) for j, n in zip(judged, names)]))


# ------------------------------------------------------------------ backends

class PoolBackend:
    """A local process pool over the allowed CPUs (each worker imports the module once)."""

    def __init__(self, jobs: int):
        self.executor = concurrent.futures.ProcessPoolExecutor(max_workers=jobs)

    def map(self, tasks):
        return list(self.executor.map(evaluate, tasks))

    def close(self):
        self.executor.shutdown(cancel_futures=True)


class RayBackend:
    """The same tasks as Ray remote functions: a local cluster by default, or an existing one at
    --ray-address (whose nodes must see this tree and its build at the same paths)."""

    def __init__(self, jobs: int, address=None):
        import ray
        self.ray = ray
        env = {"HEXAPOD_BUILD_DIR": str(paths.build_dir()), "HEXAPOD_ROOT": str(paths.ROOT),
               "PYTHONPATH": os.pathsep.join([str(paths.ROOT / "tools")] + sys.path)}
        kwargs = {"runtime_env": {"env_vars": env}, "log_to_driver": False, "include_dashboard": False}
        if address:
            ray.init(address=address, **kwargs)
        else:
            ray.init(num_cpus=jobs, **kwargs)
        self.remote = ray.remote(num_cpus=1)(evaluate)

    def map(self, tasks):
        return self.ray.get([self.remote.remote(t) for t in tasks])

    def close(self):
        self.ray.shutdown()


def make_backend(args):
    if args.backend == "ray":
        return RayBackend(args.jobs, args.ray_address)
    return PoolBackend(args.jobs)


# ------------------------------------------------------------------ methods

class PiBB:
    """PI^BB (Stulp & Sigaud 2012, 'Policy improvement methods: between black-box optimization
    and episodic reinforcement learning'): sample around the mean, weight each sample by
    exp(-h (J - min J) / (max J - min J)), move the mean to the weighted average and the
    covariance to the weighted scatter about the old mean (their covariance adaptation), with a
    floor so that the search never stops exploring. Box [0, 1]^n, by clipping."""

    def __init__(self, x0, sigma0, popsize, seed, h=10.0, min_sigma=0.01):
        self.mean = np.asarray(x0, dtype=float)
        self.cov = np.eye(len(x0)) * sigma0 ** 2
        self.popsize, self.h, self.min_var = popsize, h, min_sigma ** 2
        self.rng = np.random.default_rng(seed)
        self.best = (math.inf, self.mean.copy())

    def ask(self):
        eps = self.rng.multivariate_normal(np.zeros(len(self.mean)), self.cov, size=self.popsize)
        return [np.clip(self.mean + e, 0.0, 1.0) for e in eps]

    def tell(self, xs, costs):
        xs, costs = np.asarray(xs), np.asarray(costs, dtype=float)
        spread = costs.max() - costs.min()
        weights = np.exp(-self.h * (costs - costs.min()) / (spread if spread > 0 else 1.0))
        weights /= weights.sum()
        eps = xs - self.mean
        self.mean = self.mean + weights @ eps
        self.cov = (eps * weights[:, None]).T @ eps + np.eye(len(self.mean)) * self.min_var
        k = int(np.argmin(costs))
        if costs[k] < self.best[0]:
            self.best = (float(costs[k]), xs[k].copy())

    def sigma(self) -> float:
        return float(np.sqrt(np.mean(np.diag(self.cov))))


class Cma:
    """CMA-ES from the `cma` package (Hansen), in the same box. Its random draws come from
    NumPy's global generator, seeded by its 'seed' option: a checkpoint keeps that state."""

    def __init__(self, x0, sigma0, popsize, seed):
        import cma
        self.es = cma.CMAEvolutionStrategy(list(x0), sigma0, {"bounds": [0.0, 1.0], "seed": seed,
                                                               "popsize": popsize, "verbose": -9})
        self.best = (math.inf, np.asarray(x0, dtype=float))

    def ask(self):
        return [np.asarray(x) for x in self.es.ask()]

    def tell(self, xs, costs):
        self.es.tell([list(x) for x in xs], list(costs))
        k = int(np.argmin(costs))
        if costs[k] < self.best[0]:
            self.best = (float(costs[k]), np.asarray(xs[k]).copy())

    def sigma(self) -> float:
        return float(self.es.sigma)


def make_method(name, x0, sigma0, popsize, seed):
    return Cma(x0, sigma0, popsize, seed) if name == "cma" else PiBB(x0, sigma0, popsize, seed)


# ------------------------------------------------------------------ a search

def refinement(unit_x) -> dict:
    return {p.name: p.value(u) for p, u in zip(PARAMETERS, unit_x)}


def base_values(config: dict, gait: str) -> list:
    from .sweep import get_path
    values = []
    for p in PARAMETERS:
        v = get_path(config, p.name)
        values.append(v[gait] if isinstance(v, dict) else v)
    return values


def library_refinements(path: Path) -> dict:
    """The `refine <gait> <field> <value>` lines of a gait library file: {gait: {field: value}}."""
    out = {}
    for line in Path(path).read_text().splitlines():
        words = line.split()
        if len(words) == 4 and words[0] == "refine":
            out.setdefault(words[1], {})[words[2]] = float(words[3])
    return out


def start_point(args, base: dict, gait: str) -> list:
    """The search's start in the unit box: the config's values, or those --start-from names."""
    values = dict(zip([p.name for p in PARAMETERS], base_values(base, gait)))
    for path in args.start_from or []:
        values.update(library_refinements(path).get(gait, {}))
    return [p.unit_of(values[p.name]) for p in PARAMETERS]


def envelope_configs(base: dict, count: int, seed: int, out: Path) -> list:
    """The base config and `count` seeded random envelope combinations (sweep.random_cases),
    written once under out/configs: each candidate is scored on all of them."""
    from . import sweep
    out.mkdir(parents=True, exist_ok=True)
    cases = [("base", {})] + [(c.id, c.edits) for c in (sweep.random_cases(base, count, seed) if count else [])]
    written = []
    for name, edits in cases:
        path = out / f"{name}.yaml"
        sweep.dump_config(sweep.make_config(base, edits), path)
        written.append((name, str(path)))
    return written


class NoReference(Exception):
    """The shipped gait does not walk in one of the configs: nothing to learn against."""


def shipped_references(backend, gait: str, configs: list, duration: float, settle: float):
    """The shipped gait in each config: ({config name: {"cot", "speed"}}, which the cost compares
    a candidate with, and the shipped gait's own mean cost, above 1 where it sits within 80 % of a
    bound). Raises NoReference naming the configs it does not walk in."""
    shipped = backend.map([{"config": path, "gait": gait, "duration": duration, "settle": settle, "refine": {}}
                           for _, path in configs])
    bad = [(name, j["reason"]) for (name, _), j in zip(configs, shipped) if not j["ok"]]
    if bad:
        raise NoReference(f"the shipped {gait} does not walk in " + ", ".join(f"{n} ({why})" for n, why in bad)
                          + ": no reference to learn against")
    references = {name: {"cot": j["cot"], "speed": j["speed"]} for (name, _), j in zip(configs, shipped)}
    own_cost = float(np.mean([cost(j, references[name], duration) for (name, _), j in zip(configs, shipped)]))
    return references, own_cost


def search(args, backend, out: Path, method: str, seed: int, gait: str, configs: list, references: dict,
           show_progress: bool, shipped_cost=None) -> dict:
    """One search; resumes from out/checkpoint.pkl when --resume and it is there."""
    import yaml
    out.mkdir(parents=True, exist_ok=True)
    checkpoint = out / "checkpoint.pkl"
    base = yaml.safe_load(Path(args.config).read_text())
    x0 = start_point(args, base, gait)
    # What the search's result depends on besides --generations: --resume refuses a checkpoint
    # made with other values.
    settings = {"method": method, "seed": seed, "gait": gait, "population": args.population, "sigma": args.sigma,
                "duration": args.duration, "settle": args.settle, "configs": [Path(c).read_text() for _, c in configs],
                "envelope_cost": args.envelope_cost,
                "start": [round(x, 12) for x in x0]}
    if args.resume and checkpoint.exists():
        state = pickle.loads(checkpoint.read_bytes())
        if state.get("settings", settings) != settings:
            differ = sorted(k for k in settings if state["settings"].get(k) != settings[k])
            _refuse(f"--resume: {checkpoint} was made with other {', '.join(differ)}; give another --out")
        np.random.set_state(state["numpy_state"])
        optimiser, history = state["optimiser"], state["history"]
    else:
        optimiser, history = make_method(method, x0, args.sigma, args.population, seed), []
    bar = progress_bar(args.generations, f"learn {gait} {method} seed {seed}", show_progress, unit="gen")
    bar.update(len(history))
    for generation in range(len(history), args.generations):
        xs = optimiser.ask()
        tasks = [{"config": path, "gait": gait, "duration": args.duration, "settle": args.settle,
                  "refine": refinement(x)} for x in xs for _, path in configs]
        judged = backend.map(tasks)
        costs = []
        for i in range(len(xs)):
            per_config = judged[i * len(configs):(i + 1) * len(configs)]
            costs.append(candidate_cost(per_config, [name for name, _ in configs], references, args.duration,
                                        args.envelope_cost))
        optimiser.tell(xs, costs)
        best_cost, best_x = optimiser.best
        history.append({"generation": generation + 1, "costs": costs, "best_cost": best_cost,
                        "best": refinement(best_x), "sigma": optimiser.sigma(),
                        "passed": [all(j.get("pass_", False) for j in judged[i * len(configs):(i + 1) * len(configs)])
                                   for i in range(len(xs))]})
        tmp = checkpoint.with_suffix(".tmp")
        tmp.write_bytes(pickle.dumps({"optimiser": optimiser, "history": history, "settings": settings,
                                      "numpy_state": np.random.get_state()}))
        tmp.replace(checkpoint)
        bar.update(1)
        bar.set_postfix_str(f"best {best_cost:.3f}")
        if not show_progress:
            print(f"learn: {gait} {method} seed {seed}: generation {generation + 1}/{args.generations}, "
                  f"best cost {best_cost:.3f}", flush=True)
    bar.close()
    best_cost, best_x = optimiser.best
    record = {"gait": gait, "method": method, "seed": seed, "parameters": [p.name for p in PARAMETERS],
              "box": {p.name: [p.low, p.high] for p in PARAMETERS}, "start": refinement(x0),
              "start_from": [str(p) for p in args.start_from or []],
              "best": refinement(best_x), "best_cost": best_cost, "population": args.population,
              "generations": args.generations, "sigma0": args.sigma, "duration_s": args.duration,
              "settle_s": args.settle,
              "envelope": {"count": args.envelope, "seed": args.envelope_seed, "cost": args.envelope_cost},
              "configs": [name for name, _ in configs], "references": references, "shipped_cost": shipped_cost,
              "history": history}
    (out / "record.json").write_text(json.dumps(record, indent=1))
    return record


# ------------------------------------------------------------------ checks of the result

def final_check(args, backend, gait: str, refine: dict, out: Path) -> dict:
    """The learned gait against the shipped one: 20 s at the base config (every walking bound,
    cost of transport, speed); the same two at the benchmark's 1 ms tight-tolerance reference
    physics (bench.REFERENCE_EDITS), since the search scores the cost of transport at the
    config's step, whose error is in it (the explicit PD spring's work added 38 % to the
    ripple's at 5 ms: docs/simulator.md, "Joint control"); and, with --check-count, the seeded
    random envelope of the sweep (sweep seed 1, not the envelope learned on)."""
    import yaml
    from . import sweep
    base = yaml.safe_load(Path(args.config).read_text())
    configs = envelope_configs(base, args.check_count, 1, out / "check-configs")
    reference = out / "check-configs" / "reference.yaml"
    sweep.dump_config(sweep.make_config(base, REFERENCE_EDITS), reference)
    tasks = [{"config": path, "gait": gait, "duration": 20.0, "settle": 4.0, "refine": r}
             for path in [str(reference)] + [p for _, p in configs] for r in ({}, refine)]
    judged = backend.map(tasks)
    at_reference, judged = judged[:2], judged[2:]
    shipped, learned = judged[0], judged[1]
    envelope = {"count": len(configs) - 1, "shipped_passed": sum(bool(j.get("pass_")) for j in judged[2::2]),
                "learned_passed": sum(bool(j.get("pass_")) for j in judged[3::2]),
                "learned_failed": {name: (j.get("failed") or j.get("reason"))
                                   for (name, _), j in zip(configs[1:], judged[3::2]) if not j.get("pass_")}}
    return {"shipped": shipped, "learned": learned, "envelope": envelope,
            "reference": {"edits": REFERENCE_EDITS, "shipped": at_reference[0], "learned": at_reference[1]}}


# ------------------------------------------------------------------ the command

HELP = """\
The parameter vector (per gait, searched in the unit box, mapped linearly onto these ranges):
""" + "\n".join(f"  {p.name:<48} {p.low:g} .. {p.high:g} {p.unit}{' (integer)' if p.integer else ''}"
                for p in PARAMETERS) + """
Each candidate's values replace the config's in that gait's demonstration only; the library is
trained again (ELANFIS, 10 ms) and walked in the in-process rollout (hexapod_rollout: the states
of a lock-step run, bit for bit). Stride, period and duty factor stay the config's.

The cost of a candidate: the mean over the base config and --envelope random envelope configs
(sweep.random_cases, --envelope-seed) of
  cost of transport / the shipped gait's in the same config
  + for duty, lags, touchdowns per cycle, height and attitude: 0 up to 80 % of the walking
    bound, 1 at the bound, +5 per bound beyond it
  + for |speed / the shipped gait's - 1|: 0 up to 3 %, 1 at 5 %, +5 per 5 % beyond
and 10 (+ the share of the run not reached) for a rollout that errors, stops or falls.
With --envelope-cost bounds: the base config's cost of transport ratio plus the mean over all
the configs of the rest (the penalties), so the envelope holds the bounds and the base alone
sets the cost, as the learning's must-show judges it.

Methods: cma (CMA-ES, the `cma` package) and pibb (PI^BB, Stulp & Sigaud 2012).
Backends: pool (a local process pool, --jobs workers) and ray (Ray remote functions: a local
cluster of --jobs CPUs, or --ray-address ADDR). The same seeds give the same result on both.

Writes under --out, per gait, method and seed: record.json (seeds, parameters, every cost),
checkpoint.pkl (--resume goes on from it), curve.png, and <gait>_gait_library.txt, the best
candidate's library for hexapod-controller --gait-library. With --doc: the table and the
learning curves of every search in the document (docs/learning.md).

Examples:
  tools/hexapod learn --gait tripod --method cma --generations 20
  tools/hexapod learn --gait tripod,ripple --method cma,pibb --seeds 1,2,3 --doc docs/learning.md
"""


def add_arguments(parser):
    parser.formatter_class = argparse.RawDescriptionHelpFormatter
    parser.epilog = HELP
    parser.add_argument("--gait", default="tripod", help="gait or gaits to learn, comma-separated (default tripod)")
    parser.add_argument("--method", default="cma", help="cma, pibb or both, comma-separated (default cma)")
    parser.add_argument("--seeds", default="1", help="seeds, comma-separated; one search per seed (default 1)")
    parser.add_argument("--generations", type=int, default=20, help="generations per search (default 20)")
    parser.add_argument("--population", type=int, default=10, help="candidates per generation (default 10)")
    parser.add_argument("--sigma", type=float, default=0.15, help="initial step in the unit box (default 0.15)")
    parser.add_argument("--duration", type=float, default=12.0, help="simulated seconds per rollout (default 12)")
    parser.add_argument("--settle", type=float, default=4.0, help="seconds before the walk is judged (default 4)")
    parser.add_argument("--envelope", type=int, default=0,
                        help="random envelope configs each candidate is also scored on (default 0: the base only)")
    parser.add_argument("--envelope-seed", type=int, default=7,
                        help="their seed (default 7; the final check uses the sweep's seed 1)")
    parser.add_argument("--envelope-cost", choices=("all", "bounds"), default="all",
                        help="all: the mean over the configs of cost of transport and penalties (default); "
                             "bounds: the base config's cost of transport plus the mean of every config's "
                             "penalties (the envelope keeps the bounds, the base sets the cost)")
    parser.add_argument("--check-count", type=int, default=60,
                        help="random envelope configs of the final check (sweep seed 1; default 60, 0: none)")
    parser.add_argument("--config", type=Path, default=paths.default_config(), help="base config")
    parser.add_argument("--start-from", type=Path, metavar="LIBRARY", action="append",
                        help="start each gait's search from the refinement in this gait library (its 'refine' "
                             "lines; a gait none refines starts from the config's values); repeatable")
    parser.add_argument("--backend", choices=BACKENDS, default="pool", help="pool (default) or ray")
    parser.add_argument("--ray-address", help="an existing Ray cluster (default: start a local one)")
    parser.add_argument("--jobs", type=int, default=len(os.sched_getaffinity(0)),
                        help=f"parallel rollouts (default: every allowed CPU, {len(os.sched_getaffinity(0))} here)")
    parser.add_argument("--out", type=Path, default=paths.ROOT / "runs" / "learn", help="output directory")
    parser.add_argument("--resume", action="store_true", help="go on from the checkpoints in --out")
    parser.add_argument("--doc", type=Path, help="write the table and the curves here (e.g. docs/learning.md)")
    parser.add_argument("--note", action="append", default=[], metavar="TEXT",
                        help="a paragraph for --doc, under its header (e.g. where the other learning documents are); "
                             "repeatable")
    parser.add_argument("--library-dir", type=Path,
                        help="also copy each gait's best library here (e.g. config/learned)")
    add_progress_argument(parser)


def _refuse(message):
    """Bad input: the message and exit 2, as argparse does."""
    print(f"learn: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def _list(text, allowed, what):
    items = [t.strip() for t in text.split(",") if t.strip()]
    bad = [t for t in items if allowed is not None and t not in allowed]
    if not items or bad:
        _refuse(f"--{what}: unknown {', '.join(bad) or '(none)'}; expected some of {', '.join(allowed)}")
    return items


def _check_args(args, parser_error):
    if args.generations < 1 or args.population < 2:
        parser_error("--generations must be >= 1 and --population >= 2")
    if not (0 < args.sigma <= 1):
        parser_error("--sigma must be in (0, 1]")
    if not (args.duration > 0 and 0 <= args.settle < args.duration):
        parser_error("--duration must be > 0 and --settle in [0, duration)")
    if args.envelope < 0 or args.check_count < 0 or args.jobs < 1:
        parser_error("--envelope and --check-count must be >= 0, --jobs >= 1")
    if not args.config.exists():
        parser_error(f"--config: {args.config} does not exist")
    for path in getattr(args, "start_from", None) or []:
        if not path.exists():
            parser_error(f"--start-from: {path} does not exist")


def run(args) -> int:
    import yaml
    from . import learn_report
    gaits = _list(args.gait, GAITS, "gait")
    methods = _list(args.method, METHODS, "method")
    try:
        seeds = [int(s) for s in _list(args.seeds, None, "seeds")]
    except ValueError:
        _refuse("--seeds must be integers, e.g. 1,2,3")
    _check_args(args, _refuse)
    show = progress_enabled(args.progress)
    base = yaml.safe_load(Path(args.config).read_text())
    started = time.monotonic()
    backend = make_backend(args)
    try:
        results = {}
        configs = envelope_configs(base, args.envelope, args.envelope_seed, args.out / "configs")
        for gait in gaits:
            try:
                references, shipped_cost = shipped_references(backend, gait, configs, args.duration, args.settle)
            except NoReference as err:
                print(f"learn: error: {err}", file=sys.stderr)
                return 1
            for method in methods:
                for seed in seeds:
                    out = args.out / f"{gait}-{method}-s{seed}"
                    record = search(args, backend, out, method, seed, gait, configs, references, show, shipped_cost)
                    module = paths.rollout_module()
                    library = out / f"{gait}_gait_library.txt"
                    module.train_library(config=str(args.config), refine={gait: record["best"]}, out=str(library))
                    learn_report.curve_figure([record], out / "curve.png")
                    results[(gait, method, seed)] = record
            # The best search of this gait, checked at 20 s and across the envelope.
            best = min((r for k, r in results.items() if k[0] == gait), key=lambda r: r["best_cost"])
            # Kept with what it checked: a --resume that changes none of it reads it back.
            check_path = args.out / gait / "final_check.json"
            checked = {"refine": best["best"], "count": args.check_count, "reference": REFERENCE_EDITS,
                       "config": Path(args.config).read_text(), "build": str(paths.build_dir())}
            saved = json.loads(check_path.read_text()) if args.resume and check_path.exists() else {}
            if saved.get("checked") == checked:
                check = saved
            else:
                check = dict(final_check(args, backend, gait, best["best"], args.out / gait), checked=checked)
                check_path.parent.mkdir(parents=True, exist_ok=True)
                check_path.write_text(json.dumps(check, indent=1))
            best["final_check"] = check
            summary = learn_report.check_line(gait, best, check)
            print(f"learn: {summary}")
            if args.library_dir:
                args.library_dir.mkdir(parents=True, exist_ok=True)
                src = args.out / f"{gait}-{best['method']}-s{best['seed']}" / f"{gait}_gait_library.txt"
                (args.library_dir / src.name).write_text(src.read_text())
                print(f"learn: wrote {args.library_dir / src.name}")
        wall = time.monotonic() - started
        if args.doc:
            learn_report.write_document(args, results, wall)
            print(f"learn: wrote {args.doc}")
        print(f"learn: {len(results)} searches in {wall / 60:.1f} min of wall time; records under {args.out}")
        return 0
    finally:
        backend.close()


main = command_main("learn", run)
