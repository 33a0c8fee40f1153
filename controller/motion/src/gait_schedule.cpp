#include "hexapod/motion/gait_schedule.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "hexapod/motion/locomotion_controller.hpp"

namespace hexapod {

namespace {

constexpr double kPiOver180 = motion::kPi / 180.0;

// The whole of `text` as a finite number, or throw naming the entry.
double numberIn(const std::string& text, const std::string& item, const char* what) {
  try {
    std::size_t used = 0;
    const double value = std::stod(text, &used);
    if (used == text.size() && std::isfinite(value)) return value;
  } catch (const std::exception&) {
  }
  throw std::invalid_argument("schedule entry '" + item + "': " + what + " must be a number, got '" + text + "'");
}

void parseItem(const std::string& word, const std::string& item, ScheduleEntry& entry) {
  const auto eq = word.find('=');
  const std::string key = word.substr(0, eq), value = eq == std::string::npos ? "" : word.substr(eq + 1);
  if (eq == std::string::npos) {
    if (word == "straight") {
      entry.straight = true;
    } else if (parseGaitName(word, entry.gait) && !entry.has_gait) {
      entry.has_gait = true;
    } else {
      throw std::invalid_argument("schedule entry '" + item + "': '" + word +
                                  "' is not one gait (tripod, ripple, wave or stand) or a steering item "
                                  "(turn=RAD_S, heading=DEG, straight, stride=SCALE) or a leg item (limp=LEG, lock=LEG, restore=LEG)");
    }
  } else if (key == "turn" && !entry.has_turn_rate) {
    entry.has_turn_rate = true;
    entry.turn_rate_rad_s = numberIn(value, item, "turn (rad/s)");
  } else if (key == "heading" && !entry.has_heading) {
    entry.has_heading = true;
    entry.heading_rad = numberIn(value, item, "heading (degrees)") * kPiOver180;
  } else if (key == "stride" && !entry.has_stride_scale) {
    entry.has_stride_scale = true;
    entry.stride_scale = numberIn(value, item, "stride (a scale)");
    if (std::fabs(entry.stride_scale) > kMaxStrideScale) {
      throw std::invalid_argument("schedule entry '" + item + "': stride must be within -1.5 and 1.5");
    }
  } else if ((key == "limp" || key == "lock" || key == "restore") && !entry.has_leg_failure) {
    const double number = numberIn(value, item, "the leg (1 to 6)");
    if (number != std::floor(number) || number < 1 || number > kNumLegs) {
      throw std::invalid_argument("schedule entry '" + item + "': " + key + "= takes a leg number 1 to 6, got '" +
                                  value + "'");
    }
    entry.has_leg_failure = true;
    entry.leg = static_cast<int>(number) - 1;
    entry.leg_failure = key == "limp" ? LegFailure::Limp : key == "lock" ? LegFailure::Locked : LegFailure::None;
  } else {
    throw std::invalid_argument("schedule entry '" + item + "': '" + word +
                                "' is not turn=RAD_S, heading=DEG, stride=SCALE, limp=LEG, lock=LEG or "
                                "restore=LEG (each once)");
  }
}

}  // namespace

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
    std::stringstream words(item.substr(colon + 1));
    std::string word;
    bool any = false;
    while (std::getline(words, word, ':')) {
      parseItem(word, item, entry);
      any = true;
    }
    if (!any) {
      throw std::invalid_argument("schedule entry '" + item + "': gait must be tripod, ripple, wave or stand");
    }
    if (entry.straight && (entry.has_turn_rate || entry.has_heading)) {
      throw std::invalid_argument("schedule entry '" + item + "': straight with a turn or heading");
    }
    if (entry.has_turn_rate && entry.has_heading) {
      throw std::invalid_argument("schedule entry '" + item + "': a turn rate or a heading, not both");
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

std::string describe(const ScheduleEntry& entry) {
  std::string out;
  auto add = [&out](const std::string& part) { out += (out.empty() ? "" : ", ") + part; };
  char buf[64];
  if (entry.has_gait) add(gaitName(entry.gait));
  if (entry.has_stride_scale) {
    std::snprintf(buf, sizeof buf, "stride %.3f", entry.stride_scale);
    add(buf);
  }
  if (entry.has_turn_rate) {
    std::snprintf(buf, sizeof buf, "turn %.3f rad/s", entry.turn_rate_rad_s);
    add(buf);
  }
  if (entry.has_heading) {
    std::snprintf(buf, sizeof buf, "heading %.1f deg", entry.heading_rad / kPiOver180);
    add(buf);
  }
  if (entry.straight) add("straight");
  if (entry.has_leg_failure) {
    std::snprintf(buf, sizeof buf, "leg %d %s", entry.leg + 1, legFailureName(entry.leg_failure));
    add(buf);
  }
  return out;
}

namespace motion {

bool applyScheduleEntry(const ScheduleEntry& entry, LocomotionController& controller) {
  if (entry.has_gait && !controller.requestGait(entry.gait, 0.0, 0.0)) return false;
  if (entry.has_stride_scale) controller.setStrideScale(entry.stride_scale);
  if (entry.has_turn_rate) controller.setTurnRate(entry.turn_rate_rad_s);
  if (entry.has_heading) controller.setHeading(entry.heading_rad);
  if (entry.straight) controller.stopSteering();
  if (entry.has_leg_failure && !controller.setLegFailure(entry.leg, entry.leg_failure)) return false;
  return true;
}

}  // namespace motion

}  // namespace hexapod
