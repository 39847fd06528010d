// SPDX-License-Identifier: Apache-2.0
#include "vlm_protocol.hpp"

#include "json_limits.hpp"
#include "lisn/core/controller_params.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>

namespace lisn::vlm_protocol {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

std::string argumentsText(const Json& args) { return args.is_string() ? args.get<std::string>() : args.dump(); }

// {"name" | "tool": ..., "arguments" | "args" | "parameters": ...}, one call in JSON text.
bool readCallObject(const Json& c, int& synthesised, std::vector<ToolCall>& calls) {
  if (!c.is_object()) return false;
  std::string name;
  for (const char* key : {"name", "tool"})
    if (c.contains(key) && c[key].is_string()) name = c[key].get<std::string>();
  if (name.empty()) return false;
  std::string args = "{}";
  for (const char* key : {"arguments", "args", "parameters"})
    if (c.contains(key)) args = argumentsText(c[key]);
  calls.push_back({"call_" + std::to_string(++synthesised), name, args});
  return true;
}

// Hermes-style blocks, as Qwen and Hermes models write them when the server's tool parser is
// off: <tool_call>{"name": ..., "arguments": {...}}</tool_call>, one or more.
void hermesCalls(const std::string& text, int& synthesised, std::vector<ToolCall>& calls) {
  constexpr std::string_view kOpen = "<tool_call>", kClose = "</tool_call>";
  for (std::size_t at = text.find(kOpen); at != std::string::npos; at = text.find(kOpen, at)) {
    const std::size_t start = at + kOpen.size();
    const std::size_t end = text.find(kClose, start);
    if (end == std::string::npos) break;
    try {
      readCallObject(json_limits::parse(text.substr(start, end - start)), synthesised, calls);
    } catch (const std::exception&) {
      // a block that is not JSON: no call from it
    }
    at = end + kClose.size();
  }
}

// LISN's JSON in the content: an object with a "tool_calls" array, anywhere in the text
// (models wrap it in prose or a code fence).
void jsonTextCalls(const std::string& text, int& synthesised, std::vector<ToolCall>& calls) {
  const auto a = text.find('{'), b = text.rfind('}');
  if (a == std::string::npos || b == std::string::npos || b <= a) return;
  try {
    const Json inner = json_limits::parse(text.substr(a, b - a + 1));
    if (inner.is_object() && inner.contains("tool_calls") && inner["tool_calls"].is_array())
      for (const Json& c : inner["tool_calls"]) readCallObject(c, synthesised, calls);
  } catch (const std::exception&) {
    // prose that happens to contain braces: no calls
  }
}

}  // namespace

std::string parseReply(const std::string& body, int status, Reply& out) {
  Json j;
  try {
    j = json_limits::parse(body);
  } catch (const std::exception& e) {  // a syntax error, a number beyond a double, too deep
    if (status >= 400) return "HTTP " + std::to_string(status) + " with a body that is not JSON: " + clippedForNote(body, 200);
    return "the reply is not valid JSON (" + clippedForNote(e.what(), 200) + ")";
  }
  if (j.is_object() && j.contains("error")) {  // OpenAI-style, also with HTTP 200 (LM Studio)
    const Json& e = j["error"];
    const std::string msg = e.is_object() && e.contains("message") && e["message"].is_string() ? e["message"].get<std::string>() : e.dump();
    const std::string code = e.is_object() && e.contains("code") ? (e["code"].is_string() ? e["code"].get<std::string>() : e["code"].dump()) : "";
    const std::string type = e.is_object() && e.contains("type") && e["type"].is_string() ? e["type"].get<std::string>() : "";
    out.quota = code == "insufficient_quota" || type == "insufficient_quota";
    return "the server answered with an error (HTTP " + std::to_string(status) + "): " + clippedForNote(msg) +
           (code.empty() ? "" : " [" + clippedForNote(code, 80) + "]");
  }
  if (j.is_object() && j.contains("object") && j["object"] == "error")  // vLLM's top-level error
    return "the server answered with an error (HTTP " + std::to_string(status) + "): " +
           clippedForNote(j.contains("message") && j["message"].is_string() ? j["message"].get<std::string>() : j.dump());
  if (status >= 400) return "HTTP " + std::to_string(status);
  if (!j.is_object() || !j.contains("choices") || !j["choices"].is_array() || j["choices"].empty())
    return "the reply has no choices";
  if (j.contains("usage") && j["usage"].is_object()) {
    const Json& u = j["usage"];
    if (u.contains("prompt_tokens") && u["prompt_tokens"].is_number_integer()) out.prompt_tokens = u["prompt_tokens"].get<long>();
    if (u.contains("completion_tokens") && u["completion_tokens"].is_number_integer())
      out.completion_tokens = u["completion_tokens"].get<long>();
  }
  const Json& choice = j["choices"][0];
  if (!choice.is_object()) return "the reply's choice is not an object";
  const Json msg = choice.contains("message") && choice["message"].is_object() ? choice["message"] : Json::object();
  if (msg.contains("content") && msg["content"].is_string()) out.text = msg["content"].get<std::string>();
  int synthesised = 0;
  if (msg.contains("tool_calls") && msg["tool_calls"].is_array()) {  // whatever finish_reason says
    for (const Json& c : msg["tool_calls"]) {
      if (!c.is_object()) continue;  // a call that is not an object calls nothing
      const Json fn = c.contains("function") && c["function"].is_object() ? c["function"] : Json::object();
      ToolCall call;
      call.id = c.contains("id") && c["id"].is_string() && !c["id"].get<std::string>().empty() ? c["id"].get<std::string>()
                                                                                               : "call_" + std::to_string(++synthesised);
      call.name = fn.contains("name") && fn["name"].is_string() ? fn["name"].get<std::string>() : "";
      call.arguments = fn.contains("arguments") ? argumentsText(fn["arguments"]) : "{}";  // objects: llama-server, Ollama
      out.calls.push_back(call);
    }
  }
  if (out.calls.empty() && !out.text.empty()) hermesCalls(out.text, synthesised, out.calls);
  if (out.calls.empty() && !out.text.empty()) jsonTextCalls(out.text, synthesised, out.calls);
  if (out.calls.empty() && out.text.empty()) return "the reply is empty (no content, no tool calls)";
  return {};
}

bool refusesTools(const std::string& error) {
  const std::string e = lower(error);
  for (const char* sign : {"enable-auto-tool-choice", "tool choice requires", "tools param requires", "--jinja", "unsupported param: tools",
                           "does not support tools", "tools are not supported", "tool calling is not supported"})
    if (e.find(sign) != std::string::npos) return true;
  return false;
}

bool refusesImages(const std::string& error) {
  const std::string e = lower(error);
  for (const char* sign : {"image input is not supported", "provide the mmproj", "is not a multimodal model",
                           "does not support image", "does not support vision", "multimodal is not supported"})
    if (e.find(sign) != std::string::npos) return true;
  return false;
}

std::optional<int> imageLimit(const std::string& error) {
  const std::string e = lower(error);
  const auto at = e.find("at most ");
  if (at == std::string::npos || e.find("image", at) == std::string::npos) return std::nullopt;
  int n = 0;
  if (std::sscanf(e.c_str() + at, "at most %d image", &n) != 1 || n < 0) return std::nullopt;
  return n;
}

std::string jsonProtocolInstructions(const SafetyEnvelope& envelope) {
  std::string out =
      "\n\nThis server takes no tools, so answer in JSON. Reply with one JSON object and nothing else:\n"
      "{\"tool_calls\": [{\"name\": \"<tool name>\", \"arguments\": {<its arguments>}}, ...]}\n"
      "with an empty list when nothing needs to change. The results of calls that look at the view come back in the "
      "next message. The tools, with their arguments as JSON Schema:\n";
  const Json schemas = Json::parse(ToolDispatcher::schemasJson(envelope));
  for (const Json& s : schemas) {
    const Json& fn = s["function"];
    out += "- " + fn["name"].get<std::string>() + ": " + fn.value("description", "") + " Arguments: " + fn["parameters"].dump() + "\n";
  }
  return out;
}

std::string parameterTable(const SafetyEnvelope& envelope) {
  const ControllerParams defaults;
  std::string out;
  char line[200];
  for (const ParamSpec& spec : kControllerParamSpecs) {
    const std::string_view name = spec.name;
    if (name != "max_lin_vel" && name != "max_rot_vel" && name.rfind("sfm_", 0) != 0) continue;  // the five the prompt's rules use
    std::snprintf(line, sizeof line, "  %s: default %.3g%s%s, range [%g, %g]", std::string(name).c_str(), defaults.*(spec.member), spec.unit.empty() ? "" : " ",
                  std::string(spec.unit).c_str(), spec.min, spec.max);
    out += line;
    if (name == "max_lin_vel") {
      std::snprintf(line, sizeof line, " (the robot is capped at %g m/s)", envelope.hw_max_linear);
      out += line;
    } else if (name == "max_rot_vel") {
      std::snprintf(line, sizeof line, " (the robot is capped at %g rad/s)", envelope.hw_max_angular);
      out += line;
    }
    out += "\n";
  }
  std::snprintf(line, sizeof line, "  A weight changes by at most %g per update.", envelope.max_weight_step);
  return out + line;
}

std::string currentParameters(const ControllerParams& p) {
  char line[240];
  std::snprintf(line, sizeof line,
                "Controller now: max_lin_vel %.2f m/s, max_rot_vel %.2f rad/s, sfm_goal_weight %.2f, sfm_obstacle_weight %.2f, "
                "sfm_people_weight %.2f.",
                p.max_lin_vel, p.max_rot_vel, p.sfm_goal_weight, p.sfm_obstacle_weight, p.sfm_people_weight);
  return line;
}

}  // namespace lisn::vlm_protocol
