// SPDX-License-Identifier: Apache-2.0
// The one tool dispatcher on any call: the input's first line is the tool's name, the rest its
// arguments (JSON text as on the wire; a second call follows a '\f', so that calls within one
// update chain). Both are made valid UTF-8 first, as every caller's are: they come from JSON
// strings (a reply's), which hold nothing else. A call is applied or rejected with a reason;
// it never throws, and whatever it applies keeps the safety envelope and can be recorded.
#include "fuzz_support.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>

namespace {

// The bytes with each invalid UTF-8 sequence replaced by U+FFFD, as a JSON string would hold them.
std::string asUtf8(std::string_view bytes) {
  using Json = nlohmann::json;
  return Json::parse(Json(std::string(bytes)).dump(-1, ' ', false, Json::error_handler_t::replace)).get<std::string>();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto calls = lisn::fuzz::splitFiles({reinterpret_cast<const char*>(data), size}, 3);
  const lisn::ControllerParams start;
  lisn::ToolDispatcher dispatcher;
  dispatcher.begin(start);
  lisn::fuzz::SeeingPerception eyes;
  lisn::Modulation m;
  int k = 0;
  for (const std::string_view call : calls) {
    const auto eol = call.find('\n');
    lisn::ToolCall c;
    c.id = "call_" + std::to_string(++k);
    c.name = asUtf8(call.substr(0, eol));
    c.arguments = eol == std::string_view::npos ? std::string() : asUtf8(call.substr(eol + 1));
    // Every other input without perception: the tools that need it must say so.
    const lisn::ToolOutcome o = dispatcher.dispatch(c, m, (size % 2) ? nullptr : &eyes);
    if (o.call_id != c.id) lisn::fuzz::broken("the outcome names another call");
  }
  lisn::fuzz::checkModulation(m, dispatcher.envelope());
  lisn::fuzz::checkRecordable(m);
  return 0;
}
