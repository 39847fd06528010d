// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private to lisn::modulation: JSON from outside (a server's reply, a model's tool arguments, a
// recording) parsed with a bound on its depth, so that nothing recursive (printing, copying,
// comparing) can overflow the stack on a body nested 300,000 deep.
#include <nlohmann/json.hpp>

#include <stdexcept>
#include <string_view>

namespace lisn::json_limits {

inline constexpr int kMaxDepth = 64;

/// Thrown by parse() for a value nested deeper than kMaxDepth.
class TooDeep : public std::runtime_error {
 public:
  TooDeep() : std::runtime_error("nested deeper than 64 levels") {}
};

/// nlohmann::json::parse with the depth bound: throws its exceptions for bad JSON (a syntax
/// error, a number beyond a double), TooDeep for a value too deep.
inline nlohmann::json parse(std::string_view text) {
  return nlohmann::json::parse(text, [](int depth, nlohmann::json::parse_event_t, nlohmann::json&) {
    if (depth > kMaxDepth) throw TooDeep();
    return true;
  });
}

}  // namespace lisn::json_limits
