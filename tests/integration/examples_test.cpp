// The examples for robot software in client/examples/, run against a real semmapd so that they
// cannot rot: each drives a session through a synthetic sequence and must leave its map behind.
#include <sys/wait.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include <gtest/gtest.h>

#include "server_fixture.h"

namespace semmap {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

/// Runs a shell command line; returns its exit status.
int shell(const std::string& line) {
  const int status = std::system(line.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

class Examples : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::uniqueTempDir("semmap-examples");
    daemon_ = std::make_unique<test::Daemon>(dir_);
    daemon_->start();
  }
  void TearDown() override {
    daemon_.reset();
    fs::remove_all(dir_);
  }

  /// Runs an example with the server in its environment and Debian's tools first on PATH.
  int runExample(const std::string& command, const std::string& session) {
    const std::string line = "env PATH=/usr/bin:/bin:$PATH SEMMAP_SERVER=http://127.0.0.1:" +
                             std::to_string(daemon_->port()) + " " + command + " '" +
                             test::syntheticSequence().dir + "' " + session + " > '" +
                             (dir_ / "example.log").string() + "' 2>&1";
    const int code = shell(line);
    std::ifstream in(dir_ / "example.log");
    std::stringstream s;
    s << in.rdbuf();
    log_ = s.str();
    return code;
  }

  /// The session's details, found by name.
  json sessionNamed(const std::string& name) {
    auto c = daemon_->client();
    const auto list = c.Get("/v1/sessions");
    EXPECT_TRUE(list);
    const json sessions = json::parse(list->body)["sessions"];
    for (const json& s : sessions) {
      if (s["name"] == name)
        return json::parse(c.Get("/v1/sessions/" + s["id"].get<std::string>())->body);
    }
    ADD_FAILURE() << "no session named " << name << " in " << list->body;
    return json::object();
  }

  void expectAMapOfTheSequence(const json& session) {
    const std::size_t frames = test::syntheticSequence().frames.size();
    EXPECT_EQ(session["frames"], frames) << log_;
    EXPECT_TRUE(session["grid"].get<bool>());
    EXPECT_GE(session["objects"].get<int>(), 8) << log_;
    bool oven = false;
    for (const json& c : session["classes"])
      oven = oven || (c["name"] == "oven" && c["objects"] == 1);
    EXPECT_TRUE(oven) << session.dump();
  }

  fs::path dir_;
  std::unique_ptr<test::Daemon> daemon_;
  std::string log_;
};

TEST_F(Examples, CurlDrivesASession) {
  if (shell("command -v curl > /dev/null") != 0) GTEST_SKIP() << "curl is not installed";
  const std::string script = std::string(SEMMAP_SOURCE_DIR) + "/client/examples/curl_session.sh";
  ASSERT_EQ(runExample("bash '" + script + "'", "curl-example"), 0) << log_;
  EXPECT_NE(log_.find("nearest oven: object"), std::string::npos) << log_;
  EXPECT_NE(log_.find("bytes (.ot)"), std::string::npos) << log_;
  expectAMapOfTheSequence(sessionNamed("curl-example"));
}

TEST_F(Examples, PythonRequestsDrivesASession) {
  if (shell("/usr/bin/python3 -c 'import requests' > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "Debian's python3-requests is not installed (scripts/install-deps.sh)";
  }
  const std::string script = std::string(SEMMAP_SOURCE_DIR) + "/client/examples/python_session.py";
  ASSERT_EQ(runExample("/usr/bin/python3 '" + script + "'", "python-example"), 0) << log_;
  EXPECT_NE(log_.find("nearest "), std::string::npos) << log_;
  const json summary = json::parse(log_.substr(log_.rfind('{')), nullptr, false);
  ASSERT_FALSE(summary.is_discarded()) << log_;
  const json session = sessionNamed("python-example");
  EXPECT_EQ(summary["session"], session["id"]);
  expectAMapOfTheSequence(session);
}

}  // namespace
}  // namespace semmap
