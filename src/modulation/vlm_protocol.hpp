// SPDX-License-Identifier: Apache-2.0
#pragma once
// Private to lisn::modulation: the wire side of the VLM client, what servers answer and how
// their answers are read (docs/servers.md): replies (native tool calls, Hermes-style
// <tool_call> blocks in the content, LISN's JSON in the content), the errors that say a server
// takes no tools or fewer images, the JSON protocol's instructions, and the parameter table the
// prompt quotes.
#include "lisn/modulation/tools.hpp"
#include "lisn/modulation/vlm.hpp"

#include <nlohmann/json.hpp>

#include <optional>
#include <string>
#include <vector>

namespace lisn::vlm_protocol {

using Json = nlohmann::json;

/// What a reply holds.
struct Reply {
  std::vector<ToolCall> calls;
  std::string text;         ///< the content, when it is a string
  bool quota = false;       ///< an insufficient-quota error: not retried
  std::optional<long> prompt_tokens, completion_tokens;  ///< `usage`, when the server reports it
};

/// Reads a chat completion: tool calls from `tool_calls` (arguments as a string or, as some
/// servers send them, an object; a missing id synthesised), else from `<tool_call>{...}</tool_call>`
/// blocks in the content (vLLM and llama-server when their tool parser is off), else from a JSON
/// object in the content with a "tool_calls" array of {"name" (or "tool"), "arguments" (or
/// "args")}. Returns an error message, empty when the reply is usable.
std::string parseReply(const std::string& body, int status, Reply& out);

/// Whether a server's error says it takes no tools (vLLM without auto tool choice, llama-server
/// without --jinja, Ollama's models without tool support, a server that rejects the field).
bool refusesTools(const std::string& error);

/// The number of images a server's error says a request may carry (vLLM's
/// "At most N image(s) may be provided in one request."), if it says so.
std::optional<int> imageLimit(const std::string& error);
/// Whether a server's error says it takes no images at all (llama-server without the model's
/// projector, a text-only model on vLLM or Ollama): retrying cannot help, the server must change.
bool refusesImages(const std::string& error);

/// The JSON protocol's instructions, appended to the system prompt: the exact shape of an
/// answer, and every tool with its arguments (from the tool schemas).
std::string jsonProtocolInstructions(const SafetyEnvelope& envelope);

/// The controller parameters the modulator sets, each with its default, range and unit (from
/// ControllerParams and kControllerParamSpecs, and the robot's limits in the envelope): what
/// the prompt's "{{parameters}}" stands for, so that it cannot drift from the code.
std::string parameterTable(const SafetyEnvelope& envelope);

/// The five parameters' current values, one line, for each view's caption.
std::string currentParameters(const ControllerParams& params);

}  // namespace lisn::vlm_protocol
