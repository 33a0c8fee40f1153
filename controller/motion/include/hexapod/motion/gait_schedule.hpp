// A gait schedule: "0:tripod,10:ripple,20:wave" switches gait at controller
// times 0 s, 10 s and 20 s. Applied in controller time, so a lock-step run
// switches at the same tick every time.
#pragma once

#include <stdexcept>
#include <string>
#include <vector>

#include "hexapod/config.hpp"

namespace hexapod {

struct ScheduleEntry {
  double t_s = 0;
  Gait gait = Gait::Tripod;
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

}  // namespace hexapod
