// SPDX-License-Identifier: Apache-2.0
#pragma once
// A fake OpenAI-compatible server for the tests: httplib on 127.0.0.1, any free port, answering
// chat completions with a handler on its own thread while in scope.
#include <httplib.h>

#include <chrono>
#include <string>
#include <thread>
#include <utility>

namespace lisn::testing {

class LocalServer {
 public:
  explicit LocalServer(httplib::Server::Handler handler) {
    server_.Post("/v1/chat/completions", std::move(handler));
    port_ = server_.bind_to_any_port("127.0.0.1");
    thread_ = std::thread([this] { server_.listen_after_bind(); });
    while (!server_.is_running()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  ~LocalServer() {
    server_.stop();
    thread_.join();
  }
  LocalServer(const LocalServer&) = delete;
  LocalServer& operator=(const LocalServer&) = delete;
  [[nodiscard]] std::string endpoint() const { return "http://127.0.0.1:" + std::to_string(port_) + "/v1"; }

 private:
  httplib::Server server_;
  std::thread thread_;
  int port_ = 0;
};

}  // namespace lisn::testing
