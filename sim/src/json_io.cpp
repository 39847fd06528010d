// SPDX-License-Identifier: Apache-2.0
#include "json_io.hpp"

#include <cerrno>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <system_error>

namespace lisn {

void to_json(Json& j, const ToolCallRecord& c) {
  j = Json{{"name", c.name}, {"arguments", c.arguments}, {"ok", c.ok}, {"result", c.result}};
}

void to_json(Json& j, const ModulationEvent& e) {
  j = Json{{"requested_at_s", e.requested_at_s}, {"applied_at_s", e.applied_at_s}, {"applied", e.summary},
           {"text", e.text}, {"notes", e.notes}, {"calls", e.calls}};
}

void to_json(Json& j, const RegionViolation& r) {
  j = Json{{"region", r.region}, {"start_s", r.start_s}, {"duration_s", r.duration_s}, {"severity", r.severity}};
}

void to_json(Json& j, const EpisodeMetrics& m) {
  j = Json::object();
  j["success"] = m.success;
  j["failure"] = m.failure;
  j["collisions"] = m.collisions;
  j["path_smoothness"] = m.path_smoothness;
  j["subject_score"] = nullable(m.subject_score);
  j["region_score"] = nullable(m.region_score);
  j["time_to_goal_s"] = nullable(m.time_to_goal_s);
  j["path_length_m"] = m.path_length_m;
  j["min_person_distance_m"] = nullable(m.min_person_distance_m);
  j["avg_person_distance_m"] = nullable(m.avg_person_distance_m);
  j["intimate_pct"] = nullable(m.intimate_pct);
  j["personal_pct"] = nullable(m.personal_pct);
  j["social_pct"] = nullable(m.social_pct);
  j["time_not_moving_s"] = m.time_not_moving_s;
  j["avg_speed_mps"] = m.avg_speed;
  j["avg_abs_acceleration_mps2"] = m.avg_abs_acceleration;
  j["avg_abs_jerk_mps3"] = m.avg_abs_jerk;
  j["duration_s"] = m.duration_s;
  j["violations"] = m.violations;
}

namespace sim {

void writeFileAtomically(const std::filesystem::path& file, std::string_view text) {
  std::filesystem::path tmp = file;
  tmp += ".partial";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("cannot write " + file.string() + ": " + std::strerror(errno));
    out.write(text.data(), static_cast<std::streamsize>(text.size()));
    out.flush();
    if (!out) {
      const std::string why = std::strerror(errno);
      out.close();
      std::error_code ignored;
      std::filesystem::remove(tmp, ignored);
      throw std::runtime_error("cannot write " + file.string() + ": " + why);
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw std::runtime_error("cannot write " + file.string() + ": " + ec.message());
  }
}

}  // namespace sim
}  // namespace lisn
