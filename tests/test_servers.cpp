// SPDX-License-Identifier: Apache-2.0
// The VLM client against fakes of each server family, each behaving as the real one does in
// what the client meets (docs/servers.md): OpenAI (native and parallel tool calls, image
// detail, usage), vLLM (one image a request by default, answered with its 400; tools only with
// auto tool choice, else its 400; Hermes <tool_call> blocks in the content when its parser is
// off), Ollama's /v1 (no `detail`, tool calls with object arguments and no id), llama-server
// (tools only with --jinja, else its 500). Every profile runs a full episode of each of the
// three methods with replies applied.
#include "lisn/modulation/vlm.hpp"
#include "lisn/sim/episode.hpp"
#include "lisn/sim/task_loader.hpp"
#include "local_server.hpp"

#include <catch2/catch.hpp>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <atomic>
#include <filesystem>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

using Catch::Matchers::Contains;
using nlohmann::json;

namespace {

using lisn::testing::LocalServer;

// How a fake server family behaves.
struct Family {
  const char* name;
  lisn::VlmConfig::Server server;
  int max_images = 0;  ///< > 0: more images in one request are refused, as vLLM does
  enum class Tools { kNative, kRefusedVllm, kRefusedLlamaCpp, kHermesInContent } tools = Tools::kNative;
  bool object_arguments_no_id = false;  ///< Ollama's shape of a tool call
  bool usage = false;                   ///< OpenAI reports token usage
  bool parallel = false;                ///< two tool calls in one reply
};

class FamilyServer {
 public:
  explicit FamilyServer(Family f)
      : family_(f), server_([this](const httplib::Request& req, httplib::Response& res) {
          const json body = json::parse(req.body);
          {
            std::lock_guard<std::mutex> lock(mu_);
            requests_.push_back(body);
          }
          const auto [status, reply] = answer(body);
          res.status = status;
          res.set_content(reply.dump(), "application/json");
        }) {}
  std::string endpoint() const { return server_.endpoint(); }
  std::vector<json> requests() {
    std::lock_guard<std::mutex> lock(mu_);
    return requests_;
  }

 private:
  static json text(const std::string& content) {
    return {{"choices", {{{"index", 0}, {"finish_reason", "stop"}, {"message", {{"role", "assistant"}, {"content", content}}}}}}};
  }

  std::pair<int, json> answer(const json& body) const {
    int images = 0;
    for (const json& m : body["messages"])
      if (m["content"].is_array())
        for (const json& part : m["content"])
          if (part.value("type", "") == "image_url") {
            ++images;
            if (family_.server == lisn::VlmConfig::Server::kOllama && part["image_url"].contains("detail"))
              return {400, {{"error", {{"message", "the fake Ollama was sent a detail"}, {"type", "invalid_request_error"}}}}};
          }
    if (family_.max_images > 0 && images > family_.max_images)  // vLLM's answer, word for word
      return {400, {{"object", "error"}, {"message", "At most " + std::to_string(family_.max_images) + " image(s) may be provided in one request."},
                    {"type", "BadRequestError"}, {"param", nullptr}, {"code", 400}}};
    const bool has_tools = body.contains("tools");
    if (has_tools && family_.tools == Family::Tools::kRefusedVllm)
      return {400, {{"object", "error"}, {"message", "\"auto\" tool choice requires --enable-auto-tool-choice and --tool-call-parser to be set"},
                    {"type", "BadRequestError"}, {"param", nullptr}, {"code", 400}}};
    if (has_tools && family_.tools == Family::Tools::kRefusedLlamaCpp)
      return {500, {{"error", {{"code", 500}, {"message", "tools param requires --jinja flag"}, {"type", "server_error"}}}}};
    const std::string system = body["messages"][0]["content"].get<std::string>();
    if (system.find("{'action': k}") != std::string::npos) return {200, text("The way ahead is clear. {'action': 6}")};
    if (system.find("Move DIRECTION with SPEED") != std::string::npos) return {200, text("Move straight with constant speed")};
    // The modulator: a speed and, with two calls, a goal weight.
    json calls = json::array({{{"name", "update_sfm_param"}, {"arguments", {{"param_name", "max_lin_vel"}, {"value", 0.6}}}}});
    if (family_.parallel) calls.push_back({{"name", "update_sfm_param"}, {"arguments", {{"param_name", "sfm_goal_weight"}, {"value", 2.0}}}});
    if (!has_tools)  // the JSON protocol: the object the prompt asks for, in the content
      return {200, text("Slowing down.\n```json\n" + json{{"tool_calls", calls}}.dump() + "\n```")};
    if (family_.tools == Family::Tools::kHermesInContent) {
      std::string content;
      for (const json& c : calls) content += "<tool_call>\n" + c.dump() + "\n</tool_call>\n";
      return {200, text(content)};
    }
    json tool_calls = json::array();
    int k = 0;
    for (const json& c : calls) {
      json fn{{"name", c["name"]}, {"arguments", family_.object_arguments_no_id ? c["arguments"] : json(c["arguments"].dump())}};
      json call{{"type", "function"}, {"function", fn}};
      if (!family_.object_arguments_no_id) call["id"] = "call_" + std::to_string(++k);
      tool_calls.push_back(call);
    }
    json reply{{"choices", {{{"index", 0}, {"finish_reason", "tool_calls"},
                             {"message", {{"role", "assistant"}, {"content", nullptr}, {"tool_calls", tool_calls}}}}}}};
    if (family_.usage) reply["usage"] = {{"prompt_tokens", 1200}, {"completion_tokens", 30}, {"total_tokens", 1230}};
    return {200, reply};
  }

  Family family_;
  std::mutex mu_;
  std::vector<json> requests_;
  LocalServer server_;  // last: it goes (and stops answering) before what its handler reads
};

// An observation with the default controller parameters.
lisn::Observation observation(const std::string& instruction) {
  static const lisn::ControllerParams params;
  lisn::Observation obs;
  obs.instruction = instruction;
  obs.params = &params;
  return obs;
}

struct MethodCase {
  const char* method;
  lisn::VlmConfig::Method vlm_method;
  const char* applied;  // in every applied event's summary
};

}  // namespace

TEST_CASE("every server family runs a full episode of each method with its replies applied", "[vlm][servers]") {
  const std::vector<Family> families{
      {"OpenAI", lisn::VlmConfig::Server::kOpenAI, 0, Family::Tools::kNative, false, true, true},
      {"vLLM with auto tool choice, one image a request", lisn::VlmConfig::Server::kVllm, 1, Family::Tools::kNative},
      {"vLLM without auto tool choice", lisn::VlmConfig::Server::kVllm, 1, Family::Tools::kRefusedVllm},
      {"vLLM with the Hermes parser off", lisn::VlmConfig::Server::kVllm, 1, Family::Tools::kHermesInContent},
      {"Ollama", lisn::VlmConfig::Server::kOllama, 0, Family::Tools::kNative, true},
      {"llama-server without --jinja", lisn::VlmConfig::Server::kLlamaCpp, 0, Family::Tools::kRefusedLlamaCpp},
  };
  const std::vector<MethodCase> methods{{"modulator", lisn::VlmConfig::Method::kModulator, "max_lin_vel=0.6"},
                                        {"vlm_nav", lisn::VlmConfig::Method::kVlmNav, "waypoint:"},
                                        {"vlm_social_nav", lisn::VlmConfig::Method::kVlmSocialNav, "hint:"}};
  const auto task = lisn::sim::findTask("forklift_hurry");
  for (const Family& family : families) {
    for (const MethodCase& method : methods) {
      INFO(family.name << ", " << method.method);
      FamilyServer server(family);
      lisn::VlmConfig cfg;
      cfg.endpoint = server.endpoint();
      cfg.model = "fake";
      cfg.server = family.server;
      cfg.method = method.vlm_method;
      cfg.history_images = 3;  // more than vLLM takes: its first refusal lowers it
      cfg.retries = 0;
      lisn::sim::EpisodeConfig ecfg;
      ecfg.method = method.method;
      ecfg.max_time_s = 25.0;
      ecfg.latency.seconds = 1.0;
      ecfg.modulation_period_s = 5.0;
      ecfg.encode_view = true;
      lisn::VlmModulator vlm(cfg);
      const auto r = lisn::sim::runEpisode(task, 0, 0, 0, &vlm, ecfg);
      const auto requests = server.requests();
      REQUIRE(r.modulations.size() >= 3);
      // Every request from the third on is answered and applied: the adaptations (no tools,
      // fewer images) happen once, within the first request.
      std::size_t applied = 0;
      for (std::size_t k = 0; k < r.modulations.size(); ++k) {
        INFO("reply " << k << ": " << r.modulations[k].summary << " / notes: " << (r.modulations[k].notes.empty() ? "" : r.modulations[k].notes[0]));
        if (k >= 1) CHECK_THAT(r.modulations[k].summary, Contains(method.applied));
        applied += r.modulations[k].summary.find(method.applied) != std::string::npos;
      }
      CHECK(applied >= r.modulations.size() - 1);
      // No request after the adaptations carries more images than the server takes, or tools it
      // refuses: at most two were refused (tools in the first, two images in the second view's).
      REQUIRE(requests.size() > 4);
      for (std::size_t k = 4; k < requests.size(); ++k) {
        int images = 0;
        for (const json& m : requests[k]["messages"])
          if (m["content"].is_array())
            for (const json& part : m["content"]) images += part.value("type", "") == "image_url";
        if (family.max_images > 0) CHECK(images <= family.max_images);
        CHECK(images >= 1);  // the current view always goes
        if (family.tools == Family::Tools::kRefusedVllm || family.tools == Family::Tools::kRefusedLlamaCpp) {
          CHECK_FALSE(requests[k].contains("tools"));
          for (const json& m : requests[k]["messages"]) CHECK(m["role"] != "tool");
        }
      }
      if (method.vlm_method == lisn::VlmConfig::Method::kModulator) {
        const bool fell_back = family.tools == Family::Tools::kRefusedVllm || family.tools == Family::Tools::kRefusedLlamaCpp;
        bool noted = false;
        for (const auto& ev : r.modulations)
          for (const auto& n : ev.notes) noted = noted || n.find("falling back to JSON in the reply text") != std::string::npos;
        CHECK(noted == fell_back);  // said once, in the run's notes
        if (fell_back)  // the JSON protocol's prompt gives the exact shape
          CHECK_THAT(requests.back()["messages"][0]["content"].get<std::string>(), Contains("{\"tool_calls\": [{\"name\": \"<tool name>\""));
        if (family.parallel) CHECK_THAT(r.modulations[1].summary, Contains("sfm_goal_weight=2"));
        // History: the earlier turns' calls and results are in the conversation, and the
        // current parameters are stated every turn.
        const json& last = requests.back()["messages"];
        bool summarised = false;
        for (const json& m : last)
          if (m["role"] == "assistant" && m["content"].is_string())
            summarised = summarised || m["content"].get<std::string>().find("My calls and what they did:\n- update_sfm_param") != std::string::npos;
        CHECK(summarised);
        CHECK_THAT(last.back()["content"][0]["text"].get<std::string>(), Contains("Controller now: max_lin_vel 0.60 m/s"));
      }
    }
  }
}

TEST_CASE("the prompt quotes the parameters' real defaults and the robot's limits", "[vlm][servers]") {
  FamilyServer server({"OpenAI", lisn::VlmConfig::Server::kOpenAI});
  lisn::VlmConfig cfg;
  cfg.endpoint = server.endpoint();
  cfg.model = "fake";
  lisn::VlmModulator vlm(cfg);
  vlm.request(observation("Go to the desk."));
  REQUIRE(vlm.wait());
  const std::string system = server.requests().at(0)["messages"][0]["content"].get<std::string>();
  CHECK_THAT(system, Contains("max_lin_vel: default 2 m/s, range [0, 10] (the robot is capped at 2 m/s)"));
  CHECK_THAT(system, Contains("max_rot_vel: default 1.05 rad/s, range [0, 20] (the robot is capped at 4 rad/s)"));
  CHECK_THAT(system, Contains("sfm_obstacle_weight: default 15 m/s^2"));
  CHECK_THAT(system, !Contains("1.57") && !Contains("{{parameters}}"));
}

TEST_CASE("llama-server without the model's projector: the error says so, and is not retried", "[vlm][servers]") {
  // llama-server started with -m and no --mmproj answers any image with this 500
  // (ggml-org/llama.cpp issues 13566 and 15377).
  std::atomic<int> calls{0};
  LocalServer fake([&](const httplib::Request&, httplib::Response& res) {
    ++calls;
    res.status = 500;
    res.set_content(R"({"error": {"code": 500, "message": "image input is not supported - hint: if this is unexpected, you may need to provide the mmproj", "type": "server_error"}})",
                    "application/json");
  });
  {
    lisn::VlmConfig cfg;
    cfg.endpoint = fake.endpoint();
    cfg.model = "fake";
    cfg.server = lisn::VlmConfig::Server::kLlamaCpp;
    cfg.retries = 3;
    cfg.retry_base_s = 0.0;
    lisn::VlmModulator vlm(cfg);
    vlm.request(observation("Follow the doctor."));
    const auto reply = vlm.wait();
    REQUIRE(reply);
    CHECK(reply->modulation.empty());
    CHECK(calls == 1);  // 5xx is retried, but not this one
    REQUIRE_FALSE(reply->modulation.notes.empty());
    CHECK_THAT(reply->modulation.notes.back(), Contains("image input is not supported") && Contains("--mmproj"));
  }
}

TEST_CASE("a failed later round keeps what the earlier rounds applied", "[vlm][servers]") {
  // Round 1 sets a speed and asks perception; round 2 fails: the speed still applies.
  int calls = 0;
  LocalServer fake([&](const httplib::Request&, httplib::Response& res) {
    if (++calls == 1) {
      const json tc = json::array({{{"id", "a"}, {"type", "function"}, {"function", {{"name", "update_sfm_param"}, {"arguments", R"({"param_name": "max_lin_vel", "value": 0.7})"}}}},
                                   {{"id", "b"}, {"type", "function"}, {"function", {{"name", "segment_social_entities"}, {"arguments", R"({"object_names": "doctor"})"}}}}});
      res.set_content(json{{"choices", {{{"message", {{"role", "assistant"}, {"content", nullptr}, {"tool_calls", tc}}}}}}}.dump(), "application/json");
    } else {
      res.status = 503;
      res.set_content(R"({"error": {"message": "overloaded"}})", "application/json");
    }
  });
  {
    lisn::VlmConfig cfg;
    cfg.endpoint = fake.endpoint();
    cfg.model = "fake";
    cfg.retries = 0;
    lisn::VlmModulator vlm(cfg);
    vlm.request(observation("Follow the doctor."));
    const auto reply = vlm.wait();
    REQUIRE(reply);
    REQUIRE(reply->modulation.params.size() == 1);
    CHECK(reply->modulation.params[0] == std::pair<std::string, double>{"max_lin_vel", 0.7});
    CHECK_THAT(reply->modulation.notes.back(), Contains("overloaded") && Contains("(round 2)"));
  }
}

TEST_CASE("the response cache: a rerun of an episode makes no call and gives the same episode", "[vlm][servers]") {
  FamilyServer server({"OpenAI", lisn::VlmConfig::Server::kOpenAI, 0, Family::Tools::kNative, false, true});
  const auto cache = std::filesystem::temp_directory_path() / "lisn_test_cache";
  std::filesystem::remove_all(cache);
  lisn::VlmConfig cfg;
  cfg.endpoint = server.endpoint();
  cfg.model = "fake";
  cfg.cache_dir = cache.string();
  lisn::sim::EpisodeConfig ecfg;
  ecfg.max_time_s = 12.0;
  ecfg.encode_view = true;
  const auto task = lisn::sim::findTask("reception_desk");
  long prompt_tokens = 0, completion_tokens = 0;
  auto run = [&] {
    lisn::VlmModulator vlm(cfg);
    const auto r = lisn::sim::runEpisode(task, 0, 0, 0, &vlm, ecfg);
    prompt_tokens = r.timing.prompt_tokens;
    completion_tokens = r.timing.completion_tokens;
    return lisn::sim::episodeJson(r);
  };
  const std::string first = run();
  const std::size_t calls = server.requests().size();
  REQUIRE(calls >= 2);
  // The fake OpenAI reports 1200 prompt and 30 completion tokens a reply: summed for timing.json.
  CHECK(prompt_tokens == 1200 * static_cast<long>(calls));
  CHECK(completion_tokens == 30 * static_cast<long>(calls));
  CHECK(first.find("max_lin_vel=0.6") != std::string::npos);
  CHECK(run() == first);
  CHECK(server.requests().size() == calls);  // every request answered from the cache
}

TEST_CASE("the in-flight cap (max_inflight) holds across modulators", "[vlm][servers]") {
  std::atomic<int> now{0}, most{0};
  LocalServer slow([&](const httplib::Request&, httplib::Response& res) {
    const int n = ++now;
    for (int m = most.load(); n > m && !most.compare_exchange_weak(m, n);) {
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    --now;
    res.set_content(R"({"choices": [{"message": {"role": "assistant", "content": "ok"}}]})", "application/json");
  });
  auto concurrent = [&](int cap) {
    most = 0;
    lisn::VlmConfig cfg;
    cfg.endpoint = slow.endpoint();
    cfg.model = "fake";
    cfg.max_inflight = cap;
    std::vector<std::unique_ptr<lisn::VlmModulator>> vlms;
    for (int k = 0; k < 3; ++k) vlms.push_back(std::make_unique<lisn::VlmModulator>(cfg));
    for (auto& v : vlms) v->request(observation("Go to the desk."));
    for (auto& v : vlms) CHECK(v->wait());
    return most.load();
  };
  CHECK(concurrent(1) == 1);
  CHECK(concurrent(0) >= 2);  // without the cap they overlap (each call takes 300 ms)
}
