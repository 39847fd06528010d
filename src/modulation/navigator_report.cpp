// SPDX-License-Identifier: Apache-2.0
#include "lisn/modulation/modulator.hpp"

#include <cstdio>

namespace lisn {
namespace {

std::string fixed(double v, int digits = 1) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
std::string point(const Vec2& p) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.1f, %.1f)", p.x(), p.y());
  return buf;
}

}  // namespace

// Appended piece by piece: chains of `+` on temporaries trip GCC 12's -Wrestrict (bug 105329).
std::string NavigatorReport::describe(double now_s) const {
  std::string out;
  if (follow) {
    out += "Follow target ";
    out += follow->label;
    out += " (#";
    out += std::to_string(follow->target_id);
    if (follow->in_view) {
      out += "): in view at ";
      out += point(follow->last_seen_at);
    } else {
      out += "): not in view for ";
      out += fixed(now_s - follow->last_seen_s);  // s
      out += " s, last seen at ";
      out += point(follow->last_seen_at);
    }
    out += ".\n";
  }
  if (exploring) {
    out += "Exploring, looking for: ";
    out += exploring->empty() ? std::string("(unnamed)") : *exploring;
    if (watching) {
      out += "; facing person #";
      out += std::to_string(*watching);
      out += " until you answer the view that showed them";
    }
    out += ".\n";
  }
  if (goal) {
    out += "Driving to the goal ";
    out += point(*goal);
    out += ".\n";
  }
  if (!follow && !exploring && !goal) out += "No goal: the robot holds its position.\n";
  for (const std::string& r : regions) {
    out += "Marked region, ";
    out += r;
    out += ".\n";
  }
  if (!marked.empty()) {
    out += "Marked on the costmap:";
    for (const std::string& m : marked) {
      out += " ";
      out += m;
    }
    out += ".\n";
  }
  return out;
}

}  // namespace lisn
