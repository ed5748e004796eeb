#include "tests/support/test_support.h"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <opencv2/core.hpp>
#include <random>
#include <sstream>
#include <stdexcept>

namespace reenact::test {

namespace fs = std::filesystem;

namespace {

// A failed SetUpTestSuite makes GoogleTest report every test of the suite "[  SKIPPED ]" (exit 1),
// and ctest's rule for discovered GoogleTests counts that output as a skip, not a failure: a broken
// fixture would pass CI. This listener ends the binary at the first test of such a suite, before
// any SKIPPED line, with the suite named, so ctest sees a failed test.
class FailedFixtureStops : public testing::EmptyTestEventListener {
  void OnTestStart(const testing::TestInfo& test) override {
    const testing::TestSuite* suite = testing::UnitTest::GetInstance()->current_test_suite();
    if (!suite || !suite->ad_hoc_test_result().Failed()) return;
    std::fprintf(stderr, "\n[  FAILED  ] %s.SetUpTestSuite failed (see above); %s and the rest of the suite cannot run\n",
                 test.test_suite_name(), test.name());
    std::fflush(nullptr);
    std::_Exit(1);
  }
};

const bool kFailedFixtureStops = [] {
  testing::UnitTest::GetInstance()->listeners().Append(new FailedFixtureStops);
  return true;
}();

}  // namespace

fs::path data_dir() {
  const char* env = std::getenv("REENACT_TEST_DATA");
  return fs::path(env && *env ? env : REENACT_DEFAULT_TEST_DATA);
}

std::string data_file(const std::string& relative) {
  fs::path p = data_dir() / relative;
  EXPECT_TRUE(fs::exists(p)) << "test data missing: " << p << " (set REENACT_TEST_DATA to ../shared/data)";
  return p.string();
}

std::string vtest_avi() {
  const std::string p = "/usr/share/doc/opencv-doc/examples/data/vtest.avi";
  EXPECT_TRUE(fs::exists(p)) << p << " missing: install opencv-doc (scripts/setup.sh does)";
  return p;
}

namespace {

// Every test process starts with its own empty cache ($XDG_CACHE_HOME, inherited by the commands
// it runs), removed at exit: a test neither reads what another test left nor writes into the
// user's ~/.cache. A test that wants a cache of its own sets XDG_CACHE_HOME itself.
struct IsolatedCache {
  TempDir dir;
  IsolatedCache() { setenv("XDG_CACHE_HOME", dir.path().c_str(), 1); }
};
const IsolatedCache isolated_cache;

}  // namespace

TempDir::TempDir() {
  std::random_device rd;
  for (int attempt = 0; attempt < 100; ++attempt) {
    fs::path p = fs::temp_directory_path() / ("reenact_test_" + std::to_string(rd()));
    std::error_code ec;
    if (fs::create_directory(p, ec)) {
      path_ = p;
      return;
    }
  }
  throw std::runtime_error("cannot create a temporary folder");
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::permissions(path_, fs::perms::owner_all, fs::perm_options::add, ec);
  fs::remove_all(path_, ec);
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

CommandResult run_command(const std::string& command) {
  TempDir tmp;
  const std::string out_file = tmp.file("out"), err_file = tmp.file("err");
  const std::string line = command + " >" + shell_quote(out_file) + " 2>" + shell_quote(err_file);
  const int status = std::system(line.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  auto slurp = [](const std::string& f) {
    std::ifstream in(f, std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
  };
  r.out = slurp(out_file);
  r.err = slurp(err_file);
  return r;
}

void ffmpeg(const std::string& args) {
  CommandResult r = run_command("ffmpeg -nostdin -hide_banner -loglevel error -y " + args);
  // An ASSERT here would only leave this helper: the test would go on without its fixture. The
  // exception ends the test (GoogleTest reports it as a failure with this message).
  if (r.exit_code != 0) throw std::runtime_error("ffmpeg " + args + " failed (exit " + std::to_string(r.exit_code) + "): " + r.err);
}

nlohmann::json ffprobe(const std::string& args, const std::string& file) {
  CommandResult r = run_command("ffprobe -v error -of json " + args + " " + shell_quote(file));
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return nlohmann::json::parse(r.out.empty() ? "{}" : r.out);
}

double psnr(const cv::Mat& a, const cv::Mat& b) { return cv::PSNR(a, b); }

std::pair<int64_t, int64_t> parse_rational(const std::string& text) {
  const auto slash = text.find('/');
  if (slash == std::string::npos) return {std::stoll(text), 1};
  return {std::stoll(text.substr(0, slash)), std::stoll(text.substr(slash + 1))};
}

std::vector<std::string> part_files(const std::filesystem::path& dir) {
  std::vector<std::string> found;
  std::error_code ec;
  for (std::filesystem::recursive_directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    if (name.size() >= 5 && name.compare(name.size() - 5, 5, ".part") == 0) found.push_back(it->path().string());
  }
  return found;
}

}  // namespace reenact::test
