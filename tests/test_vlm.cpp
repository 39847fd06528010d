// SPDX-License-Identifier: Apache-2.0
// The VLM modulator against an in-process fake OpenAI-compatible server (cpp-httplib): the
// requests it sends, tool calls that change the robot's motion, a perception round, every
// fault, record and replay, and that the API key is written nowhere.
#include "lisn/modulation/vlm.hpp"
#include "lisn/sim/episode.hpp"
#include "lisn/sim/image.hpp"
#include "lisn/sim/task_loader.hpp"
#include "local_server.hpp"

#include <catch2/catch.hpp>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <thread>

using Catch::Matchers::Contains;
using nlohmann::json;

namespace {

constexpr const char* kKeyEnv = "LISN_TEST_FAKE_KEY";
constexpr const char* kKey = "sk-test-0123456789-secret";

json toolCallReply(const std::string& name, const json& args, const std::string& id = "call_1") {
  return {{"id", "chatcmpl-1"}, {"object", "chat.completion"},
          {"choices", {{{"index", 0}, {"finish_reason", "tool_calls"},
                        {"message", {{"role", "assistant"}, {"content", nullptr},
                                     {"tool_calls", {{{"id", id}, {"type", "function"},
                                                      {"function", {{"name", name}, {"arguments", args.dump()}}}}}}}}}}}};
}

json textReply(const std::string& text) {
  return {{"choices", {{{"index", 0}, {"finish_reason", "stop"}, {"message", {{"role", "assistant"}, {"content", text}}}}}}};
}

// A fake server answering scripted replies in order, recording what it was asked.
class FakeServer {
 public:
  struct Reply {
    int status = 200;
    std::string body;
    std::optional<std::string> retry_after;
    int delay_ms = 0;
    int drip_ms = 0;  ///< > 0: the body goes out one byte at a time, this far apart
  };
  FakeServer()
      : server_([this](const httplib::Request& req, httplib::Response& res) {
          Reply r;
          {
            std::lock_guard<std::mutex> lock(mu_);
            requests_.push_back(req.body);
            auth_.push_back(req.get_header_value("Authorization"));
            if (!script_.empty()) {
              r = script_.front();
              script_.erase(script_.begin());
            } else {
              r.body = textReply("nothing to add").dump();
            }
          }
          if (r.delay_ms) std::this_thread::sleep_for(std::chrono::milliseconds(r.delay_ms));
          res.status = r.status;
          if (r.retry_after) res.set_header("Retry-After", *r.retry_after);
          if (r.drip_ms > 0) {
            res.set_chunked_content_provider("application/json", [body = r.body, ms = r.drip_ms](std::size_t offset, httplib::DataSink& sink) {
              if (offset >= body.size()) {
                sink.done();
                return true;
              }
              std::this_thread::sleep_for(std::chrono::milliseconds(ms));
              return sink.write(body.data() + offset, 1);
            });
            return;
          }
          res.set_content(r.body, "application/json");
        }) {}
  void script(std::vector<Reply> replies) {
    std::lock_guard<std::mutex> lock(mu_);
    script_ = std::move(replies);
  }
  std::string endpoint() const { return server_.endpoint(); }
  std::vector<std::string> requests() {
    std::lock_guard<std::mutex> lock(mu_);
    return requests_;
  }
  std::vector<std::string> auth() {
    std::lock_guard<std::mutex> lock(mu_);
    return auth_;
  }

 private:
  std::mutex mu_;
  std::vector<Reply> script_;
  std::vector<std::string> requests_, auth_;
  lisn::testing::LocalServer server_;  // last: it goes (and stops answering) before what its handler reads
};

// A server that accepts a connection and then never completes its reply: silent (the request
// is read by nobody), or dripping a header line a byte at a time, each byte well within any
// read timeout, for ever. Raw sockets: httplib's server cannot stall its headers.
class StallingServer {
 public:
  enum class Mode { kSilent, kDripHeaders };
  explicit StallingServer(Mode mode) : mode_(mode) {
    listener_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = 0;
    REQUIRE(::bind(listener_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0);
    REQUIRE(::listen(listener_, 8) == 0);
    socklen_t len = sizeof addr;
    ::getsockname(listener_, reinterpret_cast<sockaddr*>(&addr), &len);
    port_ = ntohs(addr.sin_port);
    thread_ = std::thread([this] { serve(); });
  }
  ~StallingServer() {
    stop_ = true;
    ::shutdown(listener_, SHUT_RDWR);
    ::close(listener_);
    thread_.join();
  }
  std::string endpoint() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }

 private:
  void serve() {
    const int c = ::accept(listener_, nullptr, nullptr);
    if (c < 0) return;
    const std::string headers = "HTTP/1.1 200 OK\r\nX-Slow: " + std::string(100000, 'a');
    for (std::size_t k = 0; !stop_; ++k) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      if (mode_ == Mode::kDripHeaders && k < headers.size()) (void)!::send(c, headers.data() + k, 1, MSG_NOSIGNAL);
    }
    ::close(c);
  }
  Mode mode_;
  int listener_ = -1, port_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

lisn::VlmConfig config(const FakeServer& s) {
  setenv(kKeyEnv, kKey, 1);
  lisn::VlmConfig c;
  c.endpoint = s.endpoint();
  c.model = "fake-4o";
  c.api_key_env = kKeyEnv;
  c.timeout_s = 2.0;
  c.retries = 2;
  c.retry_base_s = 0.01;
  return c;
}

lisn::Observation observation() {
  static const lisn::ControllerParams params;
  lisn::Observation o;
  o.instruction = "Navigate to the reception desk.";
  o.params = &params;
  return o;
}

// An empty recording file in a directory of its own under the temp dir.
std::filesystem::path freshRecording(const std::string& dir_name) {
  const auto dir = std::filesystem::temp_directory_path() / dir_name;
  std::filesystem::create_directories(dir);
  const auto record = dir / "exchanges.jsonl";
  std::filesystem::remove(record);
  return record;
}

lisn::ModulationReply ask(lisn::VlmModulator& m, const lisn::Observation& o) {
  m.request(o);
  auto r = m.wait();
  REQUIRE(r);
  return *r;
}

}  // namespace

TEST_CASE("the request: model, roles in order, the view as a JPEG of the configured size, tools, the key", "[vlm]") {
  FakeServer server;
  server.script({{200, toolCallReply("update_sfm_param", {{"param_name", "max_lin_vel"}, {"value", 0.5}}).dump()}});
  lisn::VlmModulator vlm(config(server));
  auto obs = observation();
  lisn::sim::Image img(320, 240, {10, 200, 30});
  auto view = std::make_shared<lisn::ViewImage>();
  view->width = 320;
  view->height = 240;
  view->jpeg = lisn::sim::encodeJpeg(img, 80);
  obs.view = view;
  const auto reply = ask(vlm, obs);
  CHECK(reply.modulation.params == std::vector<std::pair<std::string, double>>{{"max_lin_vel", 0.5}});
  REQUIRE(reply.measured_latency_s);

  const auto reqs = server.requests();
  REQUIRE(reqs.size() >= 1);
  const json r = json::parse(reqs[0]);
  CHECK(r["model"] == "fake-4o");
  CHECK(r["max_tokens"] == 1000);
  REQUIRE(r["messages"].size() == 3);
  CHECK(r["messages"][0]["role"] == "system");
  CHECK_THAT(r["messages"][0]["content"].get<std::string>(), Contains("update_sfm_param"));  // our prompt
  CHECK(r["messages"][1]["role"] == "user");
  CHECK(r["messages"][1]["content"] == "Navigate to the reception desk.");  // the instruction first
  const json& parts = r["messages"][2]["content"];
  CHECK(parts[1]["type"] == "image_url");
  const std::string url = parts[1]["image_url"]["url"];
  REQUIRE(url.rfind("data:image/jpeg;base64,", 0) == 0);
  CHECK(url.substr(23) == lisn::sim::base64(view->jpeg));
  const lisn::sim::Image decoded = lisn::sim::decodeImage(view->jpeg);
  CHECK(decoded.width == 320);
  CHECK(decoded.height == 240);
  CHECK(r["tools"].size() == 6);
  for (const auto& t : r["tools"]) CHECK(t["function"]["parameters"]["type"] == "object");
  CHECK(server.auth()[0] == std::string("Bearer ") + kKey);
}

TEST_CASE("a perception call gets a second round with the tool result", "[vlm]") {
  FakeServer server;
  server.script({{200, toolCallReply("point_goal", {{"target", "the reception desk"}}, "call_A").dump()},
                 {200, textReply("Heading to the desk.").dump()}});
  lisn::VlmModulator vlm(config(server));
  // A perception that always finds the desk.
  struct Eyes final : lisn::PerceptionTools {
    std::vector<lisn::PerceivedInstance> segment(std::span<const std::string>) override { return {}; }
    lisn::PerceivedPoints point(std::string_view) override {
      lisn::PerceivedPoints p;
      p.target = "reception desk";
      p.name = "reception_desk";
      p.world_points = {lisn::Vec2(-13.7, 0.0)};
      p.image_points = {lisn::Vec2(0.5, 0.6)};
      return p;
    }
  } eyes;
  auto obs = observation();
  obs.perception = &eyes;
  const auto reply = ask(vlm, obs);
  REQUIRE(reply.modulation.goal);
  CHECK(reply.modulation.goal->x() == -13.7);
  CHECK(reply.modulation.text == "Heading to the desk.");
  const auto reqs = server.requests();
  REQUIRE(reqs.size() == 2);
  const json second = json::parse(reqs[1]);
  const json& msgs = second["messages"];
  CHECK(msgs[msgs.size() - 2]["role"] == "assistant");
  CHECK(msgs[msgs.size() - 2]["content"].is_null());
  CHECK(msgs[msgs.size() - 2]["tool_calls"][0]["id"] == "call_A");
  CHECK(msgs.back()["role"] == "tool");
  CHECK(msgs.back()["tool_call_id"] == "call_A");
  CHECK_THAT(msgs.back()["content"].get<std::string>(), Contains("goal set to (-13.7, 0)"));

  SECTION("fire and forget: one round only") {
    FakeServer s2;
    s2.script({{200, toolCallReply("point_goal", {{"target", "desk"}}).dump()}});
    auto c = config(s2);
    c.fire_and_forget = true;
    lisn::VlmModulator once(c);
    ask(once, obs);
    CHECK(s2.requests().size() == 1);
  }
}

TEST_CASE("faults become notes on an empty modulation, never a crash or a hang", "[vlm]") {
  FakeServer server;
  const std::string ok = toolCallReply("update_sfm_param", {{"param_name", "max_lin_vel"}, {"value", 0.7}}).dump();
  struct Case {
    const char* name;
    std::vector<FakeServer::Reply> script;
    const char* note;      // empty: the call succeeds in the end
    std::size_t requests;  // HTTP calls the client made
  };
  const json quota{{"error", {{"message", "You exceeded your current quota"}, {"type", "insufficient_quota"}, {"code", "insufficient_quota"}}}};
  const std::vector<Case> cases{
      {"500 then success", {{500, "{}"}, {200, ok}}, "", 2},
      {"503 until the retries run out", {{503, "{}"}, {503, "{}"}, {503, "{}"}}, "HTTP 503", 3},
      {"429 with Retry-After, then success", {{429, R"({"error": {"message": "slow down"}})", "0"}, {200, ok}}, "", 2},
      {"429 without Retry-After, then success", {{429, R"({"error": {"message": "slow down"}})"}, {200, ok}}, "", 2},
      {"429 with Retry-After: nan (ignored), then success", {{429, R"({"error": {"message": "slow down"}})", "nan"}, {200, ok}}, "", 2},
      {"429 insufficient quota: not retried", {{429, quota.dump()}}, "insufficient quota: not retried", 1},
      {"malformed JSON", {{200, "{not json"}}, "not valid JSON", 1},
      {"truncated JSON", {{200, ok.substr(0, ok.size() / 2)}}, "not valid JSON", 1},
      {"HTTP 200 with an error body", {{200, R"({"error": {"message": "model overloaded", "code": 503}})"}}, "model overloaded", 1},
      {"vLLM's top-level error", {{400, R"({"object": "error", "message": "tools need --enable-auto-tool-choice"})"}},
       "tools need --enable-auto-tool-choice", 1},
      {"no choices", {{200, R"({"choices": []})"}}, "no choices", 1},
      {"empty content", {{200, textReply("").dump()}}, "the reply is empty", 1},
      {"a timeout", {{200, ok, std::nullopt, 2500}}, "cannot reach", 1},
      // Each byte within the read timeout, the whole far beyond the call's: cut off at 1 s.
      {"a reply dripped a byte every 50 ms", {{200, ok, std::nullopt, 0, 50}}, "within the 1 s timeout (the whole call)", 1},
      {"a reply larger than max_reply_bytes", {{200, std::string(100000, ' ') + ok}}, "larger than 65536 bytes", 1},
      {"an error message of 50 kB", {{200, json{{"error", {{"message", std::string(50000, 'x')}}}}.dump()}}, "(50000 bytes in all)", 1},
  };
  for (const Case& c : cases) {
    INFO(c.name);
    server.script(c.script);
    const std::size_t before = server.requests().size();
    auto cfg = config(server);
    cfg.retries = 2;
    cfg.timeout_s = 1.0;
    cfg.max_reply_bytes = 65536;
    lisn::VlmModulator vlm(cfg);
    const auto t0 = std::chrono::steady_clock::now();
    const auto reply = ask(vlm, observation());
    // No hang: the dripped reply would take 20 s; the call is cut at its 1 s deadline (the
    // bound here is loose on purpose: it asserts no hang, not a speed).
    CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(8));
    if (std::string(c.note).empty()) {
      CHECK(reply.modulation.params.size() == 1);
      CHECK(reply.modulation.notes.empty());
    } else {
      CHECK(reply.modulation.params.empty());
      REQUIRE(reply.modulation.notes.size() == 1);
      CHECK_THAT(reply.modulation.notes[0], Contains(c.note));
      CHECK_THAT(reply.modulation.notes[0], !Contains(kKey));
      CHECK(reply.modulation.notes[0].size() < 1000);  // what the server says is clipped
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(c.requests == 1 && std::string(c.name) == "a timeout" ? 1700 : 0));
    CHECK(server.requests().size() - before >= c.requests);
  }

  SECTION("connection refused") {
    lisn::VlmConfig cfg = config(server);
    cfg.endpoint = "http://127.0.0.1:1/v1";  // nothing listens on port 1
    cfg.retries = 0;
    lisn::VlmModulator vlm(cfg);
    const auto reply = ask(vlm, observation());
    REQUIRE(reply.modulation.notes.size() == 1);
    CHECK_THAT(reply.modulation.notes[0], Contains("cannot reach http://127.0.0.1:1/v1/chat/completions"));
  }
  SECTION("configuration errors name the field") {
    lisn::VlmConfig cfg = config(server);
    cfg.endpoint = "ftp://x";
    CHECK_THROWS_WITH(lisn::VlmModulator(cfg), Contains("--endpoint must be an http:// or https:// URL"));
    cfg = config(server);
    cfg.api_key_env = "LISN_NO_SUCH_VARIABLE_SET";
    CHECK_THROWS_WITH(lisn::VlmModulator(cfg), Contains("LISN_NO_SUCH_VARIABLE_SET (--api-key-env) is not set"));
  }
}

TEST_CASE("a reply of the wrong shape is a note, never a crash: the run goes on", "[vlm][hardening]") {
  FakeServer server;
  auto call = [](const json& function) {
    return json{{"choices", {{{"message", {{"role", "assistant"}, {"content", nullptr},
                                            {"tool_calls", {{{"id", "c1"}, {"type", "function"}, {"function", function}}}}}}}}}};
  };
  std::string deep;  // a body nested 300,000 deep
  for (int k = 0; k < 300000; ++k) deep += "[";
  for (int k = 0; k < 300000; ++k) deep += "]";
  const std::vector<std::pair<const char*, std::string>> bodies{
      {"a choice that is a string", R"({"choices": ["hello"]})"},
      {"an error message that is a number", R"({"error": {"message": 5, "type": 7}})"},
      {"tool_calls: [5]", R"({"choices": [{"message": {"role": "assistant", "tool_calls": [5]}}]})"},
      {"a function name that is a number", call({{"name", 5}, {"arguments", "{}"}}).dump()},
      {"a bad multi_tool_use.parallel", call({{"name", "multi_tool_use.parallel"}, {"arguments", R"({"tool_uses": [5, {"recipient_name": 7}]})"}}).dump()},
      {"an argument 1e999", call({{"name", "update_sfm_param"}, {"arguments", R"({"param_name": "max_lin_vel", "value": 1e999})"}}).dump()},
      {"a body nested 300,000 deep", deep},
  };
  for (const auto& [name, body] : bodies) {
    INFO(name);
    server.script({{200, body}});
    auto cfg = config(server);
    cfg.retries = 0;
    lisn::VlmModulator vlm(cfg);
    const auto reply = ask(vlm, observation());  // answers (the worker survived), and the next request too
    CHECK(reply.modulation.params.empty());
    CHECK(!reply.modulation.notes.empty());
    server.script({{200, toolCallReply("update_sfm_param", {{"param_name", "max_lin_vel"}, {"value", 0.7}}).dump()}});
    const auto next = ask(vlm, observation());
    REQUIRE(next.modulation.params.size() == 1);
    CHECK(next.modulation.params[0].second == 0.7);
  }
}

namespace {
// A client of `server` with a 60 s timeout that `cancel` cuts short.
lisn::VlmConfig cancellable(const StallingServer& server, const std::atomic<bool>& cancel) {
  lisn::VlmConfig cfg;
  cfg.endpoint = server.endpoint();
  cfg.model = "fake";
  cfg.timeout_s = 60.0;
  cfg.cancel = &cancel;
  return cfg;
}
}  // namespace

TEST_CASE("a call is bounded as a whole: headers dripped for ever are cut at the deadline; a cancel cuts at once", "[vlm][hardening]") {
  SECTION("headers a byte every 100 ms, each within the read timeout") {
    StallingServer server(StallingServer::Mode::kDripHeaders);
    lisn::VlmConfig cfg;
    cfg.endpoint = server.endpoint();
    cfg.model = "fake";
    cfg.timeout_s = 1.0;
    cfg.retries = 0;
    lisn::VlmModulator vlm(cfg);
    const auto t0 = std::chrono::steady_clock::now();
    const auto reply = ask(vlm, observation());
    REQUIRE(reply.modulation.notes.size() == 1);
    CHECK_THAT(reply.modulation.notes[0], Contains("no complete reply within the 1 s timeout (the whole call)"));
    CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(8));  // no hang (loose: not a speed test)
  }
  SECTION("a silent server and a cancel: the call ends on the cancel, not its 60 s timeout") {
    StallingServer server(StallingServer::Mode::kSilent);
    std::atomic<bool> cancel{false};
    lisn::VlmModulator vlm(cancellable(server, cancel));
    vlm.request(observation());
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    cancel = true;
    const auto reply = vlm.wait();
    REQUIRE(reply);
    REQUIRE(reply->modulation.notes.size() == 1);
    CHECK_THAT(reply->modulation.notes[0], Contains("interrupted during the call"));
    vlm.request(observation());  // no new call starts once cancelled
    const auto next = vlm.wait();
    REQUIRE(next);
    CHECK_THAT(next->modulation.notes.at(0), Contains("interrupted: no call made"));
  }
  SECTION("a cancelled episode throws EpisodeCancelled instead of running on") {
    StallingServer server(StallingServer::Mode::kSilent);
    std::atomic<bool> cancel{false};
    lisn::VlmModulator vlm(cancellable(server, cancel));
    lisn::sim::EpisodeConfig ecfg;
    ecfg.cancel = &cancel;
    ecfg.max_time_s = 5.0;
    std::thread ctrl_c([&] {
      std::this_thread::sleep_for(std::chrono::milliseconds(300));
      cancel = true;
    });
    CHECK_THROWS_AS(lisn::sim::runEpisode(lisn::sim::findTask("reception_desk"), 0, 0, 0, &vlm, ecfg), lisn::sim::EpisodeCancelled);
    ctrl_c.join();
  }
}

TEST_CASE("a server that echoes the key: the key is replaced before anything keeps the reply", "[vlm][hardening]") {
  FakeServer server;
  const auto record = freshRecording("lisn_test_vlm_echo");
  auto cfg = config(server);
  cfg.record_file = record.string();
  server.script({{200, textReply(std::string("you sent Authorization: Bearer ") + kKey).dump()}});
  lisn::VlmModulator vlm(cfg);
  const auto reply = ask(vlm, observation());
  CHECK(reply.modulation.text == "you sent Authorization: Bearer [api key]");
  std::ifstream in(record);
  std::stringstream all;
  all << in.rdbuf();
  CHECK(all.str().find(kKey) == std::string::npos);
  CHECK(all.str().find("[api key]") != std::string::npos);
}

TEST_CASE("a recording that cannot be written stops the episode with an error naming it", "[vlm][hardening]") {
  FakeServer server;
  auto cfg = config(server);
  cfg.record_file = "/nonexistent-dir/exchanges.jsonl";
  lisn::VlmModulator vlm(cfg);
  vlm.request(observation());
  CHECK_THROWS_WITH(vlm.wait(), Contains("cannot append to the recording /nonexistent-dir/exchanges.jsonl"));
}

TEST_CASE("realtime clock: a model slower than the ask period still has its replies applied", "[vlm][hardening]") {
  // Replies of 1.2 s against a request every 0.1 s of sim time: before, each new request
  // dropped the reply in flight, and none was ever applied. The sim is never faster than the
  // wall clock (it may be slower, under a sanitizer), so 4 s of it hold at least two replies,
  // and several requests come while each is out.
  FakeServer server;
  std::vector<FakeServer::Reply> slow;
  for (int k = 0; k < 6; ++k)
    slow.push_back({200, toolCallReply("update_sfm_param", {{"param_name", "max_lin_vel"}, {"value", 0.5}}).dump(), std::nullopt, 1200});
  server.script(slow);
  auto cfg = config(server);
  cfg.timeout_s = 20.0;
  lisn::VlmModulator vlm(cfg);
  lisn::sim::EpisodeConfig ecfg;
  ecfg.clock = lisn::sim::Clock::kRealtime;
  ecfg.max_time_s = 4.0;
  ecfg.modulation_period_s = 0.1;
  ecfg.use_scenario_goal = true;
  const auto r = lisn::sim::runEpisode(lisn::sim::findTask("reception_desk"), 0, 0, 0, &vlm, ecfg);
  std::size_t applied = 0, replaced_notes = 0;
  for (const auto& ev : r.modulations) {
    applied += ev.summary == "max_lin_vel=0.5";
    for (const auto& n : ev.notes) replaced_notes += n.find("replaced by newer ones before a call could start") != std::string::npos;
  }
  CHECK(applied >= 2);         // the first at ~1.2 s, the next at ~2.4 s
  CHECK(replaced_notes >= 1);  // the views between them were replaced, and said so
}

TEST_CASE("replay checks each request against the recorded one", "[vlm][hardening][determinism]") {
  FakeServer server;
  server.script({{200, toolCallReply("update_sfm_param", {{"param_name", "max_lin_vel"}, {"value", 0.4}}).dump()}});
  const auto record = freshRecording("lisn_test_vlm_digest");
  auto cfg = config(server);
  cfg.record_file = record.string();
  lisn::sim::EpisodeConfig ecfg;
  ecfg.max_time_s = 4.0;
  ecfg.encode_view = true;
  {
    lisn::VlmModulator vlm(cfg);
    lisn::sim::runEpisode(lisn::sim::findTask("reception_desk"), 0, 0, 0, &vlm, ecfg);
  }
  {  // the same run replays (the model name comes from the recording)
    lisn::ReplayModulator replay(record.string());
    CHECK_NOTHROW(lisn::sim::runEpisode(lisn::sim::findTask("reception_desk"), 0, 0, 0, &replay, ecfg));
  }
  {  // another task asks another request
    lisn::ReplayModulator replay(record.string());
    CHECK_THROWS_WITH(lisn::sim::runEpisode(lisn::sim::findTask("follow_doctor"), 0, 0, 0, &replay, ecfg),
                      Contains("this run's request differs from the recorded one") && Contains("exchanges.jsonl:1"));
  }
  {  // a longer run asks more than was recorded
    lisn::ReplayModulator replay(record.string());
    ecfg.max_time_s = 25.0;
    CHECK_THROWS_WITH(lisn::sim::runEpisode(lisn::sim::findTask("reception_desk"), 0, 0, 0, &replay, ecfg),
                      Contains("the recording has no exchange left"));
  }
  const auto empty = freshRecording("lisn_test_vlm_empty");
  std::ofstream(empty).flush();
  CHECK_THROWS_WITH(lisn::ReplayModulator(empty.string()), Contains("holds no exchange"));
}

TEST_CASE("what the fuzzers found: raw bytes, numbers beyond a double, bad wrappers, deep recordings", "[vlm][hardening]") {
  // Each was an exception out of the dispatcher or the loader, or a note of invalid UTF-8 that
  // made the episode's files unwritable (tests/fuzz/regressions/).
  lisn::ToolDispatcher d;
  lisn::Modulation m;
  static const lisn::ControllerParams params;
  d.begin(params);
  CHECK_FALSE(d.dispatch({"c1", "update_sfm_param", "1e999"}, m, nullptr).ok);
  const auto wrapped = d.dispatch({"c2", "multi_tool_use.parallel", R"({"tool_uses": [5, {"recipient_name": 7}]})"}, m, nullptr);
  CHECK_FALSE(wrapped.ok);
  const auto raw = d.dispatch({"c3", "update_sfm_param", "\xc3"}, m, nullptr);
  CHECK_FALSE(raw.ok);
  CHECK_NOTHROW(json(raw.result).dump());  // valid UTF-8: a JSON file can hold it
  CHECK(lisn::validUtf8("a\xc3(b\xed\xa0\x80\xf0\x9f\x98\x80") == "a?(b???\xf0\x9f\x98\x80");

  const auto dir = std::filesystem::temp_directory_path() / "lisn_test_vlm_fuzzed";
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "big.jsonl") << R"({"status": 200, "response": "{}", "x": 1e308})" << "\n" << R"({"x": 3e308})" << "\n";
  CHECK_THROWS_WITH(lisn::VlmRecording((dir / "big.jsonl").string()), Contains("big.jsonl:2: not a JSON line"));
  std::ofstream(dir / "deep.jsonl") << std::string(100000, '[') << std::string(100000, ']') << "\n";
  CHECK_THROWS_WITH(lisn::VlmRecording((dir / "deep.jsonl").string()), Contains("nested deeper than 64 levels"));
  // A reply body "é", not JSON: the parser's message quotes the byte it stopped at, half of
  // the é; the note stays valid UTF-8.
  std::ofstream(dir / "raw.jsonl") << json{{"status", 200}, {"latency_s", 1.0}, {"response", "\xc3\xa9"}}.dump() << "\n";
  lisn::ReplayModulator replay((dir / "raw.jsonl").string());
  replay.request(observation());
  const auto r = replay.poll();
  REQUIRE(r);
  REQUIRE_FALSE(r->modulation.notes.empty());
  CHECK_THAT(r->modulation.notes[0], Contains("the reply is not valid JSON"));
  CHECK_NOTHROW(json(r->modulation.notes[0]).dump());
}

TEST_CASE("tool calls change the robot's motion; record, replay byte-identically; the key is nowhere", "[vlm][determinism]") {
  FakeServer server;
  server.script({{200, toolCallReply("update_sfm_param", {{"param_name", "max_lin_vel"}, {"value", 0.4}}).dump()}});
  const auto record = freshRecording("lisn_test_vlm");
  auto cfg = config(server);
  cfg.record_file = record.string();
  const auto task = lisn::sim::findTask("reception_desk");
  lisn::sim::EpisodeConfig ecfg;
  ecfg.max_time_s = 12.0;
  ecfg.latency.seconds = 1.0;
  ecfg.use_scenario_goal = true;
  ecfg.encode_view = true;
  std::string live;
  {
    lisn::VlmModulator vlm(cfg);
    const auto r = lisn::sim::runEpisode(task, 0, 0, 0, &vlm, ecfg);
    live = lisn::sim::episodeJson(r);
    REQUIRE_FALSE(r.modulations.empty());
    CHECK(r.modulations[0].summary == "max_lin_vel=0.4");
    double after = 0.0;
    for (std::size_t i = 0; i < r.record.t.size(); ++i)
      if (r.record.t[i] >= 2.0) after = std::max(after, r.record.linear_velocity[i]);
    CHECK(after <= 0.4 + 1e-3);  // the model's value reached the robot's motion
    CHECK(after > 0.2);
  }
  lisn::ReplayModulator replay(record.string());
  const std::string replayed = lisn::sim::episodeJson(lisn::sim::runEpisode(task, 0, 0, 0, &replay, ecfg));
  CHECK(replayed == live);
  std::ifstream in(record);
  std::stringstream all;
  all << in.rdbuf();
  CHECK(all.str().find(kKey) == std::string::npos);
  CHECK(live.find(kKey) == std::string::npos);
  CHECK(all.str().find("latency_s") != std::string::npos);
}

TEST_CASE("realtime clock: the fast loop keeps driving while the model thinks", "[vlm]") {
  FakeServer server;
  server.script({{200, toolCallReply("update_sfm_param", {{"param_name", "max_lin_vel"}, {"value", 0.3}}).dump(), std::nullopt, 600}});
  lisn::VlmModulator vlm(config(server));
  const auto task = lisn::sim::findTask("reception_desk");
  lisn::sim::EpisodeConfig ecfg;
  ecfg.clock = lisn::sim::Clock::kRealtime;
  ecfg.max_time_s = 2.0;
  ecfg.use_scenario_goal = true;
  const auto r = lisn::sim::runEpisode(task, 0, 0, 0, &vlm, ecfg);
  REQUIRE_FALSE(r.modulations.empty());
  // The reply took ≥ 0.6 s of wall time, and the sim ran at wall speed meanwhile.
  CHECK(r.modulations[0].applied_at_s - r.modulations[0].requested_at_s >= 0.55);
  CHECK(r.timing.wall_s >= 1.9);
  // Meanwhile it moved on the previous (default) parameters: here it turns toward its path.
  std::size_t k = 0;
  while (k + 1 < r.record.t.size() && r.record.t[k + 1] < r.modulations[0].applied_at_s) ++k;
  CHECK(std::abs(lisn::wrapAngle(r.record.robot[k].yaw - r.record.robot[0].yaw)) > 0.3);
}

TEST_CASE("realtime clock: a slow reply's tool calls still see its own request's view", "[vlm]") {
  // The model takes longer than the slow loop's period, so newer requests are made while it
  // thinks (they wait, the newest replacing the others); the perception it calls meanwhile must
  // still be its own request's (under ASan, a freed one is an error), and the episode waits
  // for it before its tools go.
  FakeServer server;
  server.script({{200, toolCallReply("segment_social_entities", {{"object_names", "doctor"}}).dump(), std::nullopt, 500},
                 {200, textReply("done").dump()}});
  lisn::VlmModulator vlm(config(server));
  const auto task = lisn::sim::findTask("follow_doctor");
  lisn::sim::EpisodeConfig ecfg;
  ecfg.clock = lisn::sim::Clock::kRealtime;
  ecfg.max_time_s = 1.0;
  ecfg.modulation_period_s = 0.1;
  const auto r = lisn::sim::runEpisode(task, 0, 0, 0, &vlm, ecfg);
  const auto requests = server.requests();
  REQUIRE(requests.size() >= 3);  // the first exchange's two rounds, and newer requests
  const json first = json::parse(requests[0]), answer = json::parse(requests[1]);
  CHECK(first["messages"].back()["content"][0]["text"] ==
        "Current view at t = 0.000000 s.\nController now: max_lin_vel 2.00 m/s, max_rot_vel 1.05 rad/s, sfm_goal_weight 1.00, "
        "sfm_obstacle_weight 15.00, sfm_people_weight 8.00.\nNo goal: the robot holds its position.\n");
  CHECK(answer["messages"].back()["role"] == "tool");
  CHECK(answer["messages"].back()["content"] == "marked Doctor_1 (#1, doctor)");  // seen from the start pose
  CHECK(r.sim_time_s >= 0.9);
}

TEST_CASE("the baselines over the wire: no tools, one round, their answers parsed", "[vlm][baselines]") {
  FakeServer server;
  struct Eyes final : lisn::PerceptionTools {  // a doctor at (3, 1)
    std::vector<lisn::PerceivedInstance> segment(std::span<const std::string>) override {
      lisn::PerceivedInstance p;
      p.id = 1;
      p.cls = "doctor";
      p.name = "Doctor_1";
      p.is_person = true;
      p.position = lisn::Vec2(3, 1);
      return {p};
    }
    lisn::PerceivedPoints point(std::string_view) override { return {}; }
  } eyes;
  auto obs = observation();
  obs.instruction = "Follow the doctor";
  obs.perception = &eyes;
  // The scene's names, for the baselines' own reading of the instruction.
  obs.vocabulary = std::make_shared<const lisn::SceneVocabulary>(std::vector<lisn::VocabularyEntry>{
      {lisn::VocabularyEntry::Kind::kPerson, "Doctor_1", {"Doctor_1", "doctor"}, {}}});
  auto view = std::make_shared<lisn::ViewImage>();
  view->jpeg = lisn::sim::encodeJpeg(lisn::sim::Image(64, 48, {10, 200, 30}), 80);
  obs.view = view;
  auto cfg = config(server);
  SECTION("VLM-Nav: the numbers drawn are listed, {'action': k} becomes the end of ray k") {
    server.script({{200, textReply("The doctor is slightly left. {'action': 2}").dump()}, {200, textReply("I am unsure.").dump()}});
    cfg.method = lisn::VlmConfig::Method::kVlmNav;
    lisn::VlmModulator vlm(cfg);
    obs.candidates = {{2, 1.2, 0.5}, {5, 1.7, 0.0}};
    const auto reply = ask(vlm, obs);
    REQUIRE(reply.modulation.goal);
    CHECK(reply.modulation.goal->x() == Approx(1.2 * std::cos(0.5)));
    CHECK(reply.modulation.goal->y() == Approx(1.2 * std::sin(0.5)));
    CHECK(reply.modulation.text == "The doctor is slightly left. {'action': 2}");
    const json r = json::parse(server.requests()[0]);
    CHECK_FALSE(r.contains("tools"));
    CHECK_THAT(r["messages"][0]["content"].get<std::string>(), Contains("{'action': k}"));  // tasks/prompts/vlm_nav.md
    const json& parts = r["messages"].back()["content"];
    CHECK_THAT(parts[0]["text"].get<std::string>(), Contains("the actions you can take: 2 5; 0 = turn around"));
    CHECK(parts[1]["type"] == "image_url");
    const auto unsure = ask(vlm, obs);
    CHECK(unsure.modulation.empty());
    REQUIRE(unsure.modulation.notes.size() == 1);
    CHECK_THAT(unsure.modulation.notes[0], Contains("the reply has no {'action': k}: \"I am unsure.\""));
    CHECK(server.requests().size() == 2);  // one round each
  }
  SECTION("VLM-Social-Nav: the move becomes the hint, the goal is the method's own") {
    server.script({{200, textReply("A nurse is ahead. Move left with slow down.").dump()}});
    cfg.method = lisn::VlmConfig::Method::kVlmSocialNav;
    lisn::VlmModulator vlm(cfg);
    const auto reply = ask(vlm, obs);
    CHECK(reply.modulation.velocity_hint == std::pair<double, double>{0.15, 0.15});
    REQUIRE(reply.modulation.goal);  // 2 m short of the doctor
    CHECK(reply.modulation.goal->x() == Approx(3.0 - 6.0 / std::sqrt(10.0)));
    const json r = json::parse(server.requests()[0]);
    CHECK_FALSE(r.contains("tools"));
    CHECK_THAT(r["messages"][0]["content"].get<std::string>(), Contains("Move DIRECTION with SPEED"));
  }
}

TEST_CASE("VLM-Nav over the wire drives the episode; record then replay byte-identically", "[vlm][baselines][determinism]") {
  FakeServer server;
  std::vector<FakeServer::Reply> ahead(40, {200, textReply("{'action': 6}").dump()});
  server.script(ahead);
  const auto record = freshRecording("lisn_test_vlm_nav");
  auto cfg = config(server);
  cfg.method = lisn::VlmConfig::Method::kVlmNav;
  cfg.record_file = record.string();
  const auto task = lisn::sim::findTask("forklift_hurry");
  lisn::sim::EpisodeConfig ecfg;
  ecfg.method = "vlm_nav";
  ecfg.max_time_s = 15.0;
  ecfg.latency.seconds = 1.0;
  ecfg.encode_view = true;
  ecfg.keep_views = true;
  std::string live;
  {
    lisn::VlmModulator vlm(cfg);
    const auto r = lisn::sim::runEpisode(task, 0, 0, 0, &vlm, ecfg);
    live = lisn::sim::episodeJson(r);
    REQUIRE(r.modulations.size() >= 2);
    CHECK_THAT(r.modulations[0].summary, Contains("waypoint:"));
    CHECK(r.views.size() == server.requests().size());  // every request's view was kept
    const double moved = (r.record.robot.back().position - r.record.robot.front().position).norm();
    CHECK(moved > 1.0);  // ray 6 runs straight ahead (7.5° left): the robot drove
    // The view sent is the one kept, with the numbered rays drawn: red pixels.
    const lisn::sim::Image seen = lisn::sim::decodeImage(r.views[0].jpeg);
    int red = 0;
    for (int y = seen.height / 2; y < seen.height; ++y)
      for (int x = 0; x < seen.width; ++x) red += seen.at(x, y).r > 180 && seen.at(x, y).g < 70 && seen.at(x, y).b < 70;
    CHECK(red > 200);
  }
  auto recording = std::make_shared<lisn::VlmRecording>(record.string());
  lisn::VlmConfig replay_cfg;
  replay_cfg.method = lisn::VlmConfig::Method::kVlmNav;
  lisn::ReplayModulator replay(recording, replay_cfg);
  CHECK(lisn::sim::episodeJson(lisn::sim::runEpisode(task, 0, 0, 0, &replay, ecfg)) == live);
  CHECK(recording->served() == recording->size());
}
