#include "hexapod/sim/terrain.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>

namespace hexapod::sim {

namespace {

constexpr double kTwoPi = 6.28318530717958647692;

// 10u^3 - 15u^4 + 6u^5 on [0, 1] (0 below, 1 above) and its slope: a riser
// with zero slope and curvature where it meets the treads.
double smoothStep(double u, double& slope) {
  if (u <= 0.0 || u >= 1.0) {
    slope = 0.0;
    return u <= 0.0 ? 0.0 : 1.0;
  }
  const double w = u * (1.0 - u);
  slope = 30.0 * w * w;
  return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

// A uniform double in [0, 1) from the generator's top 53 bits. std::mt19937_64
// is specified bit for bit; the standard's distributions are not, so a field
// is the same for a seed on every standard library.
double uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

void cross(const std::array<double, 3>& a, const std::array<double, 3>& b, std::array<double, 3>& out) {
  out = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

}  // namespace

void TerrainPlane::toLocalVector(const double w[3], double l[3]) const {
  l[0] = t1[0] * w[0] + t1[1] * w[1] + t1[2] * w[2];
  l[1] = t2[0] * w[0] + t2[1] * w[1] + t2[2] * w[2];
  l[2] = normal[0] * w[0] + normal[1] * w[1] + normal[2] * w[2];
}

void TerrainPlane::toLocal(const double w[3], double l[3]) const {
  const double d[3] = {w[0] - origin[0], w[1] - origin[1], w[2] - origin[2]};
  toLocalVector(d, l);
}

void TerrainPlane::toWorldVector(const double l[3], double w[3]) const {
  for (int a = 0; a < 3; ++a) w[a] = t1[a] * l[0] + t2[a] * l[1] + normal[a] * l[2];
}

void TerrainPlane::toWorld(const double l[3], double w[3]) const {
  toWorldVector(l, w);
  for (int a = 0; a < 3; ++a) w[a] += origin[a];
}

Terrain::Terrain(const TerrainParams& params) : params_(params) {
  planar_ = params.kind == TerrainKind::Flat || params.kind == TerrainKind::Slope ||
            (params.kind == TerrainKind::Steps && (params.steps_height_m == 0.0 || params.steps_count == 0)) ||
            (params.kind == TerrainKind::Heightfield && params.heightfield_rms_m == 0.0 &&
             params.heightfield_grid.heights.empty());
  if (params.kind != TerrainKind::Heightfield || planar_ || !params.heightfield_grid.heights.empty()) return;
  // The Gaussian covariance rms^2 exp(-r^2 / (2 l^2)) has a Gaussian spectrum:
  // wave vectors normal with standard deviation 1 / l per axis (Box-Muller).
  std::mt19937_64 rng(static_cast<uint64_t>(params.heightfield_seed));
  const double sigma_k = 1.0 / params.heightfield_correlation_m;
  for (int k = 0; k < kHeightfieldModes; ++k) {
    const double r = std::sqrt(-2.0 * std::log(1.0 - uniform(rng)));
    const double theta = kTwoPi * uniform(rng);
    kx_[k] = sigma_k * r * std::cos(theta);
    ky_[k] = sigma_k * r * std::sin(theta);
    phase_[k] = kTwoPi * uniform(rng);
  }
  amplitude_ = params.heightfield_rms_m * std::sqrt(2.0 / kHeightfieldModes);
}

double Terrain::stepsHeight(double x, double& dhdx) const {
  const TerrainParams& p = params_;
  double h = 0.0;
  dhdx = 0.0;
  for (int k = 0; k < p.steps_count; ++k) {
    const double edge = p.steps_first_m + k * p.steps_spacing_m;
    if (x <= edge) break;  // the edges are in order: none further on is reached
    const double rise = p.steps_pattern == StepsPattern::Stairs || k % 2 == 0 ? p.steps_height_m : -p.steps_height_m;
    double slope = 0.0;
    h += rise * smoothStep((x - edge) / p.steps_edge_m, slope);
    dhdx += rise * slope / p.steps_edge_m;
  }
  return h;
}

double Terrain::gridHeight(double x, double y, double& dhdx, double& dhdy) const {
  // Catmull-Rom in x on four rows, then in y: C1, and exact on a plane.
  // Beyond the grid its edge's heights hold (the point is clamped to it).
  const TerrainParams::Grid& g = params_.heightfield_grid;
  auto split = [](double s, int n, int& cell, double& t) {
    const double clamped = std::clamp(s, 0.0, static_cast<double>(n - 1));
    cell = std::min(static_cast<int>(std::floor(clamped)), n - 2);
    t = clamped - cell;
  };
  int i, j;
  double tx, ty;
  split((x - g.x0) / g.cell_m, g.nx, i, tx);
  split((y - g.y0) / g.cell_m, g.ny, j, ty);
  // A neighbour one beyond the grid's edge (only the spline's outer points
  // reach it) extrapolates the edge's last step linearly, so that a plane
  // is exact up to the edge.
  auto row = [&](int a, int b) {
    const double* r = &g.heights[static_cast<std::size_t>(b) * g.nx];
    if (a < 0) return 2.0 * r[0] - r[1];
    if (a >= g.nx) return 2.0 * r[g.nx - 1] - r[g.nx - 2];
    return r[a];
  };
  auto at = [&](int a, int b) {
    if (b < 0) return 2.0 * row(a, 0) - row(a, 1);
    if (b >= g.ny) return 2.0 * row(a, g.ny - 1) - row(a, g.ny - 2);
    return row(a, b);
  };
  // The Catmull-Rom segment between p1 and p2 at t, and its slope in t.
  auto spline = [](double p0, double p1, double p2, double p3, double t, double& slope) {
    const double a = -p0 + p2, b = 2 * p0 - 5 * p1 + 4 * p2 - p3, c = -p0 + 3 * p1 - 3 * p2 + p3;
    slope = 0.5 * (a + t * (2 * b + 3 * c * t));
    return 0.5 * (2 * p1 + t * (a + t * (b + c * t)));
  };
  double rows[4], rows_dx[4];
  for (int r = 0; r < 4; ++r) {
    const int b = j - 1 + r;
    rows[r] = spline(at(i - 1, b), at(i, b), at(i + 1, b), at(i + 2, b), tx, rows_dx[r]);
  }
  double unused, dy;
  const double h = spline(rows[0], rows[1], rows[2], rows[3], ty, dy);
  const double dx = spline(rows_dx[0], rows_dx[1], rows_dx[2], rows_dx[3], ty, unused);
  const bool inside_x = x > g.x0 && x < g.x0 + (g.nx - 1) * g.cell_m;
  const bool inside_y = y > g.y0 && y < g.y0 + (g.ny - 1) * g.cell_m;
  dhdx = inside_x ? dx / g.cell_m : 0.0;
  dhdy = inside_y ? dy / g.cell_m : 0.0;
  return h;
}

double Terrain::heightfieldHeight(double x, double y, double& dhdx, double& dhdy) const {
  const TerrainParams& p = params_;
  double slope = 0.0;
  const double w = smoothStep((x - p.heightfield_flat_until_m) / p.heightfield_correlation_m, slope);
  dhdx = dhdy = 0.0;
  if (w == 0.0) return 0.0;
  double f = 0.0, fx = 0.0, fy = 0.0;
  if (!p.heightfield_grid.heights.empty()) {
    f = gridHeight(x, y, fx, fy);
    dhdx = w * fx + slope / p.heightfield_correlation_m * f;
    dhdy = w * fy;
    return w * f;
  }
  for (int k = 0; k < kHeightfieldModes; ++k) {
    const double arg = kx_[k] * x + ky_[k] * y + phase_[k];
    const double c = std::cos(arg), s = std::sin(arg);
    f += c;
    fx -= kx_[k] * s;
    fy -= ky_[k] * s;
  }
  f *= amplitude_;
  fx *= amplitude_;
  fy *= amplitude_;
  dhdx = w * fx + slope / p.heightfield_correlation_m * f;
  dhdy = w * fy;
  return w * f;
}

double Terrain::heightAndGradient(double x, double y, double& dhdx, double& dhdy) const {
  dhdx = dhdy = 0.0;
  if (planar_) return 0.0;
  if (params_.kind == TerrainKind::Steps) return stepsHeight(x, dhdx);
  return heightfieldHeight(x, y, dhdx, dhdy);
}

double Terrain::height(double x, double y) const {
  double gx, gy;
  return heightAndGradient(x, y, gx, gy);
}

TerrainPlane Terrain::tangentPlane(double x, double y) const {
  double gx, gy;
  const double z = heightAndGradient(x, y, gx, gy);
  return TerrainPlane::through(x, y, z, gx, gy);
}

TerrainPlane TerrainPlane::through(double x, double y, double z, double gx, double gy) {
  TerrainPlane plane;
  plane.origin = {x, y, z};
  if (gx == 0.0 && gy == 0.0) return plane;  // level: the world's axes, exactly
  const double inv = 1.0 / std::sqrt(1.0 + gx * gx + gy * gy);
  plane.normal = {-gx * inv, -gy * inv, inv};
  // t1: the x axis projected on the plane, normalised.
  const std::array<double, 3>& n = plane.normal;
  std::array<double, 3> t1 = {1.0 - n[0] * n[0], -n[0] * n[1], -n[0] * n[2]};
  const double len = std::sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
  for (double& c : t1) c /= len;
  plane.t1 = t1;
  cross(n, t1, plane.t2);
  return plane;
}

}  // namespace hexapod::sim
