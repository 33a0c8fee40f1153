// A gait schedule: "0:tripod,10:ripple,20:wave" switches gait at controller
// times 0 s, 10 s and 20 s. Applied in controller time, so a lock-step run
// switches at the same tick every time.
//
// An entry is TIME:ITEM[:ITEM...], and an item is a gait name or a steering
// command (steering.hpp, docs/steering.md):
//   turn=R      hold a turn rate of R rad/s (positive turns left)
//   heading=D   turn to the absolute heading D degrees (world frame) and hold it
//   straight    stop steering: equal strides again
//   stride=S    the stride scale S (negative walks backwards; |S| <= 1.5)
// or a leg failure (issue 15 item 4; legs numbered 1-6 as the docs number them:
// 1-3 left fore, middle, hind, 4-6 right):
//   limp=N      leg N goes limp in the simulator; the controller walks the five-leg gait
//   lock=N      leg N locks at its angles; the same five-leg gait
//   restore=N   leg N works again; the controller walks the commanded gait
// e.g. "0:tripod,2:turn=0.05,22:turn=0", "0:ripple:stride=-1" or "5:limp=2,15:restore=2".
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "hexapod/config.hpp"

namespace hexapod {

struct ScheduleEntry {
  double t_s = 0;
  bool has_gait = false;
  Gait gait = Gait::Tripod;
  bool has_turn_rate = false;
  double turn_rate_rad_s = 0;
  bool has_heading = false;
  double heading_rad = 0;
  bool straight = false;
  bool has_stride_scale = false;
  double stride_scale = 1.0;
  bool has_leg_failure = false;
  int leg = 0;  // 0-based (the item's N - 1)
  LegFailure leg_failure = LegFailure::None;
};

class GaitSchedule {
 public:
  GaitSchedule() = default;
  // Throws std::invalid_argument naming the bad entry.
  static GaitSchedule parse(const std::string& text);
  bool empty() const { return entries_.empty(); }
  const std::vector<ScheduleEntry>& entries() const { return entries_; }
  // The entry that becomes due at or before `t`, once each; nullptr if none.
  const ScheduleEntry* takeDue(double t);

 private:
  std::vector<ScheduleEntry> entries_;
  std::size_t next_ = 0;
};

// What an entry sets, for a log line: "ripple, turn 0.050 rad/s".
std::string describe(const ScheduleEntry& entry);

namespace motion {
class LocomotionController;
// Applies an entry as the controller node and the rollout do: the gait (at
// the current period, the config's transition), the stride scale, the
// steering command, then the leg failure (the controller's side of it: the
// simulator's is the caller's). False if the controller refused the gait or
// the leg failure.
bool applyScheduleEntry(const ScheduleEntry& entry, LocomotionController& controller);
}  // namespace motion

}  // namespace hexapod
