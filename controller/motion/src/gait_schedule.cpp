#include "hexapod/motion/gait_schedule.hpp"

#include <cmath>
#include <sstream>

namespace hexapod {

GaitSchedule GaitSchedule::parse(const std::string& text) {
  GaitSchedule schedule;
  std::stringstream items(text);
  std::string item;
  double last_t = -1;
  while (std::getline(items, item, ',')) {
    const auto colon = item.find(':');
    if (colon == std::string::npos) {
      throw std::invalid_argument("schedule entry '" + item + "': expected TIME:GAIT, e.g. 10:ripple");
    }
    ScheduleEntry entry;
    try {
      std::size_t used = 0;
      entry.t_s = std::stod(item.substr(0, colon), &used);
      if (used != colon) throw std::invalid_argument("trailing characters");
    } catch (const std::exception&) {
      throw std::invalid_argument("schedule entry '" + item + "': the time must be a number of seconds");
    }
    if (!std::isfinite(entry.t_s) || entry.t_s < 0 || entry.t_s <= last_t) {
      throw std::invalid_argument("schedule entry '" + item +
                                  "': times must be >= 0 and increasing");
    }
    if (!parseGaitName(item.substr(colon + 1), entry.gait)) {
      throw std::invalid_argument("schedule entry '" + item +
                                  "': gait must be tripod, ripple, wave or stand");
    }
    last_t = entry.t_s;
    schedule.entries_.push_back(entry);
  }
  if (schedule.entries_.empty()) throw std::invalid_argument("the schedule is empty");
  return schedule;
}

const ScheduleEntry* GaitSchedule::takeDue(double t) {
  // A tick's time can sit a rounding error below the entry's time.
  constexpr double kSlack = 1e-9;
  if (next_ < entries_.size() && entries_[next_].t_s <= t + kSlack) return &entries_[next_++];
  return nullptr;
}

}  // namespace hexapod
