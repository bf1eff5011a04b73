// mealassist evaluate end to end: usage errors, a missing folder, and a small real run whose
// report holds the tables. The real run skips when ../shared/data is absent.
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace fs = std::filesystem;

namespace {

struct Result {
  int code = -1;
  std::string out;
};

Result run(const std::string& args) {
  const std::string cmd = std::string(MEALASSIST_BINARY) + " evaluate " + args + " 2>&1";
  Result r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = ::pclose(p);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace

TEST(EvaluateCli, UsageErrorsExitTwo) {
  EXPECT_EQ(run("").code, 2);
  EXPECT_EQ(run("--dataset /tmp --preset fancy").code, 2);
  EXPECT_EQ(run("--dataset /tmp --window-scale -1").code, 2);
  EXPECT_EQ(run("--bogus").code, 2);
  EXPECT_EQ(run("--help").code, 0);
}

TEST(EvaluateCli, AMissingFolderExitsOneNamingIt) {
  const Result r = run("--dataset /nonexistent/faces");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("/nonexistent/faces"), std::string::npos) << r.out;
}

TEST(EvaluateCli, AnUnwritableReportFolderFailsBeforeTheRun) {
  const Result r = run("--dataset /tmp --report /proc/mealassist_no_such_dir --no-face-free");
  EXPECT_EQ(r.code, 1);
  EXPECT_NE(r.out.find("cannot write the report folder '/proc/mealassist_no_such_dir'"), std::string::npos) << r.out;
}

TEST(EvaluateCli, WritesTheReportForASmallRealRun) {
  const fs::path lfpw = fs::path(MEALASSIST_SHARED_DATA) / "lfpw_300w_sample_superviseddescent";
  if (!fs::exists(lfpw)) GTEST_SKIP() << "shared data absent: " << lfpw;
  const fs::path out = fs::temp_directory_path() / "mealassist_eval_cli_report";
  fs::remove_all(out);
  const Result r = run("--dataset " + lfpw.string() + " --limit 2 --no-face-free --gallery 1 --report " + out.string());
  ASSERT_EQ(r.code, 0) << r.out;
  const std::string md = slurp(out / "report.md");
  EXPECT_NE(md.find("Folder `lfpw_300w_sample_superviseddescent` (2 faces"), std::string::npos) << md;
  for (const char* m : {"`thesis`", "`default`", "`opencv-haar`", "`dlib-hog68`"})
    EXPECT_NE(md.find(m), std::string::npos) << m;
  EXPECT_TRUE(fs::exists(out / "report.html"));
  EXPECT_TRUE(fs::exists(out / "plots" / "lfpw_300w_sample_superviseddescent_nostril_ced.png"));
  EXPECT_TRUE(fs::exists(out / "faces_lfpw_300w_sample_superviseddescent.csv"));
  fs::remove_all(out);
}
