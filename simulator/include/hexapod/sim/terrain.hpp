// The ground's height under the robot: terrain.kind steps and heightfield
// (docs/terrain.md). Flat ground and a uniform slope are the plane z = 0 in
// the simulator's frame (a slope tilts gravity instead, SimModel::gravity);
// steps and heightfields are a height z = h(x, y) over that plane, smooth
// (C1) so that every point has a tangent plane and a normal.
//
// The contact models meet each foot's tangent plane under it (TerrainPlane):
// the ground force of section 2.2 acts along that plane's normal and its
// tangential spring lies in it. This unit knows nothing about ODE or CVODE.
#pragma once

#include <array>

#include "hexapod/config.hpp"

namespace hexapod::sim {

// A plane in the simulator's frame: the point (x, y, z) on the surface and its
// upward unit normal n; tangent t1 (the x axis projected on the plane) and
// t2 = n x t1 complete the plane's frame, R = [t1 t2 n].
struct TerrainPlane {
  std::array<double, 3> origin{0, 0, 0};
  std::array<double, 3> t1{1, 0, 0};
  std::array<double, 3> t2{0, 1, 0};
  std::array<double, 3> normal{0, 0, 1};

  // World to the plane's frame (z' the height above the plane along n), and back.
  void toLocal(const double world[3], double local[3]) const;          // a point
  void toLocalVector(const double world[3], double local[3]) const;    // a direction
  void toWorldVector(const double local[3], double world[3]) const;
  void toWorld(const double local[3], double world[3]) const;

  // The plane through (x, y, z) with slopes dz/dx = gx, dz/dy = gy (a
  // surface's height and gradient there: Terrain::tangentPlane).
  static TerrainPlane through(double x, double y, double z, double gx, double gy);
};

// The number of Fourier modes of a heightfield: the field's statistics are
// Gaussian to within a few percent of the RMS with this many (the test
// measures them), at 64 cosines per height query.
constexpr int kHeightfieldModes = 64;

class Terrain {
 public:
  explicit Terrain(const TerrainParams& params = {});

  // True for flat ground and slopes: the surface is the plane z = 0.
  bool planar() const { return planar_; }
  // The surface height at (x, y), m.
  double height(double x, double y) const;
  // The height and its gradient (dh/dx, dh/dy).
  double heightAndGradient(double x, double y, double& dhdx, double& dhdy) const;
  // The tangent plane at (x, y).
  TerrainPlane tangentPlane(double x, double y) const;

  const TerrainParams& params() const { return params_; }

 private:
  double stepsHeight(double x, double& dhdx) const;
  double heightfieldHeight(double x, double y, double& dhdx, double& dhdy) const;
  double gridHeight(double x, double y, double& dhdx, double& dhdy) const;  // heightfield_file's

  TerrainParams params_;
  bool planar_ = true;
  // heightfield (random; a file's grid is in params_): h = w(x) sum_k a cos(kx_k x + ky_k y + phase_k), with the
  // wave vectors drawn from the Gaussian covariance's spectrum (normal, 1 / l
  // per axis) and a = rms sqrt(2 / modes).
  std::array<double, kHeightfieldModes> kx_{}, ky_{}, phase_{};
  double amplitude_ = 0;
};

}  // namespace hexapod::sim
