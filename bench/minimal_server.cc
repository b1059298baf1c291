// minimal_server: the baseline for bench/http_bench. The least a JSON-over-HTTP service can do
// on cpp-httplib with a3pd's settings (thread pool, TCP_NODELAY, unlimited keep-alive): one POST
// route that parses the body with nlohmann_json, one GET route that answers a small JSON.
//
//   minimal_server [--threads N]      prints "listening on 127.0.0.1:PORT"
#include <httplib.h>

#include <cstdio>
#include <cstdlib>
#include <nlohmann/json.hpp>
#include <string>

int main(int argc, char** argv) {
  int threads = 128;
  for (int i = 1; i + 1 < argc; ++i) {
    if (std::string(argv[i]) == "--threads") threads = std::atoi(argv[i + 1]);
  }
  httplib::Server s;
  s.new_task_queue = [threads] {
    return new httplib::ThreadPool(static_cast<std::size_t>(threads));
  };
  s.set_tcp_nodelay(true);
  s.set_keep_alive_max_count(1u << 30);
  s.set_keep_alive_timeout(2);
  s.Post("/ingest", [](const httplib::Request& req, httplib::Response& res) {
    const auto j = nlohmann::json::parse(req.body, nullptr, false);
    res.set_content(j.is_discarded() ? R"({"ok":false})" : R"({"ok":true})", "application/json");
  });
  s.Get("/query", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(R"({"approach":"auto","expected_time":152.0})", "application/json");
  });
  const int port = s.bind_to_any_port("127.0.0.1");
  std::printf("listening on 127.0.0.1:%d\n", port);
  std::fflush(stdout);
  s.listen_after_bind();
}
