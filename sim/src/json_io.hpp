// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private to lisn::sim: one JSON form per type, shared by every file that writes it (the
// episode's JSON, results.json, the slow-loop log), and the one way files are written.
#include "lisn/core/metrics.hpp"
#include "lisn/nav/navigator.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string_view>

namespace lisn {

using Json = nlohmann::ordered_json;

inline Json nullable(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }
inline Json vec(const Vec2& v) { return Json::array({v.x(), v.y()}); }

void to_json(Json& j, const ToolCallRecord& c);
void to_json(Json& j, const ModulationEvent& e);
void to_json(Json& j, const RegionViolation& v);
void to_json(Json& j, const EpisodeMetrics& m);

namespace sim {

/// JSON read back from a run's files (results.json, the journal, trajectories): nested at most
/// 64 levels (deeper throws std::runtime_error), so that no recursive copy or print of it can
/// overflow the stack. Syntax errors throw the parser's exceptions.
inline Json parseBounded(std::string_view text) {
  return Json::parse(text, [](int depth, Json::parse_event_t, Json&) {
    if (depth > 64) throw std::runtime_error("nested deeper than 64 levels");
    return true;
  });
}

/// `j` as text, a string of invalid UTF-8 (a server's raw bytes) written with U+FFFD in place
/// of the bad bytes instead of throwing: a file of the run must always be writable.
inline std::string dumpJson(const Json& j, int indent = -1) { return j.dump(indent, ' ', false, Json::error_handler_t::replace); }

/// Writes `text` to `file` whole or not at all: into a temporary file beside it, then renamed
/// over it. Throws std::runtime_error naming the file and the reason when it cannot.
void writeFileAtomically(const std::filesystem::path& file, std::string_view text);

}  // namespace sim
}  // namespace lisn
