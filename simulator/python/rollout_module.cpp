// Python's door to the in-process rollout (hexapod/sim/rollout.hpp), through
// pybind11: `import hexapod_rollout; hexapod_rollout.rollout(gait="wave")`.
// The states come back as a NumPy array, one row per control period, in
// STATE_COLUMNS order (the same 92 doubles hexapod-rollout --states writes),
// and on steps and heightfields the terrain under the feet of each state
// (TERRAIN_COLUMNS, what HEXAPOD_TERRAIN carries). terrain_height gives the
// simulator's own height function to the tools that draw the ground.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <optional>
#include <string>
#include <vector>

#include "hexapod/sim/rollout.hpp"
#include "hexapod/sim/rollout_rows.hpp"

namespace py = pybind11;

namespace {

// Per tick: t, q 12, qd 12, gait (joint_targets_t's value).
constexpr int kTargetColumns = 1 + 2 * hexapod::kNumJoints + 1;
// Per tick: t, phase 6, alpha 6, omega 6, gait, duty_factor.
constexpr int kCpgColumns = 1 + 3 * hexapod::kNumLegs + 2;
// Per state on steps and heightfields: t, height 6, normal 6x3, clearance 6 (terrain_under_feet_t).
constexpr int kTerrainColumns = 1 + 5 * hexapod::kNumLegs;
constexpr const char* kTerrainColumnNames[] = {"t", "height", "normal", "clearance"};

hexapod::Config configAt(const std::string& config_path) {
  return hexapod::loadConfig(config_path.empty() ? hexapod::defaultConfigPath() : config_path);  // ConfigError -> ValueError
}

// The terrain's height h(x, y) at each point, in the simulator's frame (a
// slope's own frame: 0 there), broadcasting x against y as NumPy does.
py::array_t<double> terrainHeight(const std::string& config_path, const py::array_t<double>& xs,
                                  const py::array_t<double>& ys) {
  const hexapod::sim::Terrain terrain(configAt(config_path).terrain);
  const py::module_ np = py::module_::import("numpy");
  const py::tuple both = np.attr("broadcast_arrays")(xs, ys);
  const auto x = np.attr("ascontiguousarray")(both[0], "float64").cast<py::array_t<double>>();
  const auto y = np.attr("ascontiguousarray")(both[1], "float64").cast<py::array_t<double>>();
  py::array_t<double> out(std::vector<py::ssize_t>(x.shape(), x.shape() + x.ndim()));
  const double* px = x.data();
  const double* py_ = y.data();
  double* po = out.mutable_data();
  const py::ssize_t n = x.size();
  {
    py::gil_scoped_release release;
    for (py::ssize_t i = 0; i < n; ++i) po[i] = terrain.height(px[i], py_[i]);
  }
  return out;
}

// {"tripod": {"gait.swing_height_b_m": 0.04, ...}, ...} -> GaitRefinements.
hexapod::motion::GaitRefinements refinementsFrom(const py::object& given) {
  using namespace hexapod;
  motion::GaitRefinements out;
  if (given.is_none()) return out;
  if (!py::isinstance<py::dict>(given)) throw py::value_error("refine must be a dict of gait -> {field: value}");
  for (const auto& [gait_key, fields] : given.cast<py::dict>()) {
    const std::string gait_name = py::str(gait_key);
    Gait gait = Gait::Stand;
    if (!parseGaitName(gait_name, gait) || gait == Gait::Stand) {
      throw py::value_error("refine: the gait must be tripod, ripple or wave, got '" + gait_name + "'");
    }
    if (!py::isinstance<py::dict>(fields)) throw py::value_error("refine['" + gait_name + "'] must be a dict");
    for (const auto& [field, value] : fields.cast<py::dict>()) {
      out[static_cast<std::size_t>(gait)].fields.emplace_back(py::str(field), value.cast<double>());
    }
  }
  return out;
}

// Bad input (an unknown or out-of-range refinement, a library trained for
// another config, demonstrations outside the joint limits) is a ValueError.
// `walked`: the gaits to train (sim::gaitsWalked); a loaded file has all three.
hexapod::motion::GaitLibrary libraryFor(const hexapod::Config& config, const std::string& library_path,
                                        const hexapod::motion::GaitRefinements& refinements,
                                        const hexapod::motion::GaitSelection& walked) {
  using hexapod::motion::GaitLibrary;
  try {
    return library_path.empty() ? GaitLibrary::train(config, refinements, walked)
                                : GaitLibrary::load(library_path, config);
  } catch (const std::exception& e) {
    throw py::value_error(e.what());
  }
}

py::dict runRollout(const std::string& config_path, const std::optional<std::string>& gait,
                     const std::string& schedule, double duration_s, bool keep_states,
                     const std::string& library_path, const py::object& refine) {
  using namespace hexapod;
  using sim::FallStats;
  if (!(duration_s >= 0)) throw py::value_error("duration_s must be >= 0, got " + std::to_string(duration_s));
  const Config config = configAt(config_path);
  if (!library_path.empty() && !refine.is_none()) {
    throw py::value_error("give gait_library or refine, not both (a library's refinements are in its file)");
  }
  const motion::GaitRefinements refinements = refinementsFrom(refine);
  sim::RolloutOptions options;
  options.gait = config.gait.initial_gait;
  if (gait && !parseGaitName(*gait, options.gait)) {
    throw py::value_error("gait must be tripod, ripple, wave or stand, got '" + *gait + "'");
  }
  options.schedule = schedule;
  options.duration_s = duration_s;
  options.keep_states = keep_states;
  options.keep_ticks = keep_states;
  sim::RolloutResult result;
  {
    const motion::GaitLibrary library = libraryFor(config, library_path, refinements, sim::gaitsWalked(config, options));
    py::gil_scoped_release release;  // the physics needs no Python: other threads may run meanwhile
    result = sim::rollout(config, library, options);
  }
  py::array_t<double> states({static_cast<py::ssize_t>(result.states.size()),
                              static_cast<py::ssize_t>(sim::kRolloutRowDoubles)});
  auto rows = states.mutable_unchecked<2>();
  for (std::size_t i = 0; i < result.states.size(); ++i) sim::rolloutRow(result.states[i], rows.mutable_data(i, 0));
  const auto n_ticks = static_cast<py::ssize_t>(result.ticks.size());
  py::array_t<double> targets({n_ticks, static_cast<py::ssize_t>(kTargetColumns)});
  py::array_t<double> cpg({n_ticks, static_cast<py::ssize_t>(kCpgColumns)});
  auto tr = targets.mutable_unchecked<2>();
  auto cr = cpg.mutable_unchecked<2>();
  for (py::ssize_t i = 0; i < n_ticks; ++i) {
    const sim::RolloutTick& k = result.ticks[static_cast<std::size_t>(i)];
    py::ssize_t c = 0;
    tr(i, c++) = k.t;
    for (double v : k.targets.q) tr(i, c++) = v;
    for (double v : k.targets.qd) tr(i, c++) = v;
    tr(i, c++) = static_cast<double>(static_cast<int>(k.cpg.gait));
    c = 0;
    cr(i, c++) = k.t;
    for (double v : k.cpg.phase) cr(i, c++) = v;
    for (double v : k.cpg.alpha) cr(i, c++) = v;
    for (double v : k.cpg.omega) cr(i, c++) = v;
    cr(i, c++) = static_cast<double>(static_cast<int>(k.cpg.gait));
    cr(i, c++) = k.cpg.duty_factor;
  }
  py::array_t<double> terrain({static_cast<py::ssize_t>(result.terrain.size()),
                               static_cast<py::ssize_t>(kTerrainColumns)});
  auto te = terrain.mutable_unchecked<2>();
  for (std::size_t i = 0; i < result.terrain.size(); ++i) {
    const sim::TerrainUnderFeet& u = result.terrain[i];
    const auto r = static_cast<py::ssize_t>(i);
    py::ssize_t c = 0;
    te(r, c++) = u.t;
    for (double v : u.height) te(r, c++) = v;
    for (const auto& n : u.normal) for (double v : n) te(r, c++) = v;
    for (double v : u.clearance) te(r, c++) = v;
  }
  py::dict out;
  out["completed"] = result.completed;
  out["control_periods"] = result.control_periods;
  out["stopped"] = result.stopped;
  out["fell"] = result.falls.fell();
  // As tools/hexapod run reads them from the simulator's end-of-run line (run.py, parse_fall_line).
  const FallStats& f = result.falls;
  py::dict falls;
  falls["fell"] = f.fell();
  falls["link_contact_steps"] = f.link_steps;
  falls["body_contact_steps"] = f.body_steps;
  falls["steps"] = result.physics_steps;
  falls["first_contact_t_s"] = f.first_t_s < 0 ? py::object(py::none()) : py::object(py::float_(f.first_t_s));
  falls["body_first_contact_t_s"] =
      f.body_first_t_s < 0 ? py::object(py::none()) : py::object(py::float_(f.body_first_t_s));
  falls["body_lowest_z_m"] = f.body_lowest_z_m;
  falls["held_steps"] = 0;
  out["falls"] = falls;
  const sim::GroundStats& g = result.ground;
  py::dict ground;
  ground["touchdowns"] = g.touchdowns;
  ground["retaken_steps"] = result.retaken_steps;
  ground["liftoffs"] = g.liftoffs;
  ground["cvode_failures"] = g.cvode_failures;
  ground["internal_steps"] = g.internal_steps;
  ground["max_solver_calls_in_a_step"] = g.max_solver_calls_in_a_step;
  ground["max_roots_in_a_step"] = g.max_roots_in_a_step;
  ground["call_limit_fallbacks"] = g.call_limit_fallbacks;
  out["ground"] = ground;
  out["states"] = states;
  out["targets"] = targets;
  out["cpg"] = cpg;
  out["terrain"] = terrain;
  out["terrain_kind"] = static_cast<int>(config.terrain.kind);
  return out;
}

}  // namespace

PYBIND11_MODULE(hexapod_rollout, m) {
  m.doc() = "The hexapod's controller and simulator in one process, with no LCM: the states of a lock-step "
            "run with the same config, gait or schedule and duration, bit for bit.";
  py::register_exception<hexapod::ConfigError>(m, "ConfigError", PyExc_ValueError);
  m.def("rollout", &runRollout, py::arg("config") = std::string(), py::arg("gait") = std::nullopt,
        py::arg("schedule") = std::string(), py::arg("duration_s") = 20.0, py::arg("keep_states") = true,
        py::arg("gait_library") = std::string(), py::arg("refine") = py::none(),
        "Run the controller and the simulator for duration_s simulated seconds, with the gait library "
        "trained from the config (refined by refine, as train_library) or loaded from gait_library "
        "(the controller's --gait-library). Returns a dict: completed, "
        "control_periods, stopped (why not completed), fell, states (one row per control period, t = 0 "
        "first, in STATE_COLUMNS order), and with them targets (t, q 12, qd 12, gait) and cpg (t, phase 6, "
        "alpha 6, omega 6, gait, duty_factor), one row per controller tick, and terrain (t, height 6, "
        "normal 6x3, clearance 6: terrain_under_feet_t, one row per state on steps and heightfields, none "
        "on flat ground or a slope) with terrain_kind (terrain_under_feet_t's KIND_ values: flat 0, slope 1, "
        "steps 2, heightfield 3).");
  m.def("terrain_height", &terrainHeight, py::arg("config"), py::arg("x"), py::arg("y"),
        "The terrain's height h(x, y) in m at each point (x and y broadcast), from the simulator's own "
        "height function (hexapod::sim::Terrain) for the config's terrain section: 0 on flat ground and on "
        "a slope, which is simulated in its own frame. config: a path; empty for the shipped config.");
  m.def(
      "train_library",
      [](const std::string& config_path, const py::object& refine, const std::string& out_path) {
        using namespace hexapod;
        const Config config = configAt(config_path);
        const motion::GaitLibrary library = libraryFor(config, "", refinementsFrom(refine), motion::kEveryWalkingGait);
        try {
          library.save(out_path);
        } catch (const std::runtime_error& e) {
          throw py::value_error(e.what());
        }
      },
      py::arg("config") = std::string(), py::arg("refine") = py::none(), py::arg("out"),
      "Train the gait library from the config, each gait's demonstration refined by refine "
      "({gait: {config path: value}}, FootPathRefinement in gait_library.hpp), and save it to out, "
      "as hexapod-train does.");
  py::list columns;
  for (const char* c : hexapod::sim::kRolloutRowColumns) columns.append(c);
  m.attr("STATE_COLUMNS") = columns;
  py::list terrain_columns;
  for (const char* c : kTerrainColumnNames) terrain_columns.append(c);
  m.attr("TERRAIN_COLUMNS") = terrain_columns;
}
