// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private to lisn::sim: one JSON form per type, shared by every file that writes it (the
// episode's JSON, results.json, the slow-loop log), and the one way files are written.
#include "lisn/core/metrics.hpp"
#include "lisn/nav/navigator.hpp"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <optional>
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

/// Writes `text` to `file` whole or not at all: into a temporary file beside it, then renamed
/// over it. Throws std::runtime_error naming the file and the reason when it cannot.
void writeFileAtomically(const std::filesystem::path& file, std::string_view text);

}  // namespace sim
}  // namespace lisn
