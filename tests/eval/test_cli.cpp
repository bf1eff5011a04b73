// mealassist evaluate end to end: usage errors, a missing folder, and a small real run whose
// report holds the tables. The real run skips when ../shared/data is absent.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/run_cli.hpp"

namespace fs = std::filesystem;

namespace {

using Result = mealassist::test::CliResult;

// Fields used: exit_code, all (stdout and stderr).
Result run(const std::string& args) { return mealassist::test::run_cli("evaluate " + args); }

std::string slurp(const fs::path& p) {
  std::ifstream in(p);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The fields of one row of a per-face CSV, quotes honoured (the conditions are quoted).
std::vector<std::string> csv_fields(const std::string& row) {
  std::vector<std::string> f(1);
  bool quoted = false;
  for (char ch : row) {
    if (ch == '"')
      quoted = !quoted;
    else if (ch == ',' && !quoted)
      f.emplace_back();
    else
      f.back() += ch;
  }
  return f;
}

// The index of column `name` in a CSV header row, -1 when it has none.
int csv_column(const std::string& header, const std::string& name) {
  const std::vector<std::string> f = csv_fields(header);
  for (std::size_t k = 0; k < f.size(); ++k)
    if (f[k] == name) return static_cast<int>(k);
  return -1;
}

}  // namespace

TEST(EvaluateCli, UsageErrorsExitTwo) {
  EXPECT_EQ(run("").exit_code, 2);
  EXPECT_EQ(run("--dataset /tmp --preset fancy").exit_code, 2);
  EXPECT_EQ(run("--dataset /tmp --window-scale -1").exit_code, 2);
  EXPECT_EQ(run("--bogus").exit_code, 2);
  const Result set = run("--dataset /tmp --set align_face_margin=abc");
  EXPECT_EQ(set.exit_code, 2);
  EXPECT_NE(set.all.find("align_face_margin"), std::string::npos) << set.all;
  EXPECT_EQ(run("--help").exit_code, 0);
}

TEST(EvaluateCli, ABadFoldExitsTwoNamingTheFlag) {
  for (const char* fold : {"3/2", "2/2", "x/2", "1/1", "0/2x"}) {
    const Result r = run(std::string("--dataset /tmp --no-face-free --no-peers --fold ") + fold);
    EXPECT_EQ(r.exit_code, 2) << fold << ": " << r.all;
    EXPECT_NE(r.all.find("--fold"), std::string::npos) << fold << ": " << r.all;
  }
}

TEST(EvaluateCli, AMissingModelFileExitsOneNamingIt) {
  const Result r =
      run("--dataset /tmp --no-face-free --no-peers --model /nonexistent/mealassist_model.bin");
  EXPECT_EQ(r.exit_code, 1) << r.all;
  EXPECT_NE(r.all.find("/nonexistent/mealassist_model.bin"), std::string::npos) << r.all;
}

TEST(EvaluateCli, AModelOrPeerModelThatIsNoRegularFileIsRefusedNotReadForever) {
  for (const char* flags :
       {"--no-peers --model /dev/zero", "--dlib-model /dev/zero", "--haar /dev/zero"}) {
    const Result r = mealassist::test::run_cli(
        std::string("evaluate --dataset /tmp --no-face-free ") + flags, std::chrono::seconds(20));
    ASSERT_TRUE(r.exited()) << r.describe();
    EXPECT_EQ(r.exit_code, 1) << flags << ": " << r.all;
    EXPECT_NE(r.all.find("'/dev/zero': is not a regular file"), std::string::npos)
        << flags << ": " << r.all;
  }
}

TEST(EvaluateCli, AMissingFolderExitsOneNamingIt) {
  const Result r = run("--dataset /nonexistent/faces");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.all.find("/nonexistent/faces"), std::string::npos) << r.all;
}

TEST(EvaluateCli, AnUnwritableReportFolderFailsBeforeTheRun) {
  const Result r = run("--dataset /tmp --report /proc/mealassist_no_such_dir --no-face-free");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.all.find("cannot write the report folder '/proc/mealassist_no_such_dir'"),
            std::string::npos)
      << r.all;
}

// --spoon: a spoon is drawn on every face with points, the same in every run; the report and
// the per-face file name the condition, and the detector sees the spoon.
TEST(EvaluateCli, SpoonDrawsOnEveryFaceWithPointsTheSameEveryRun) {
  const fs::path lfpw = fs::path(MEALASSIST_SHARED_DATA) / "lfpw_300w_sample_superviseddescent";
  if (!fs::exists(lfpw)) GTEST_SKIP() << "shared data absent: " << lfpw;
  const fs::path base = fs::temp_directory_path() / "mealassist_eval_cli_spoon";
  fs::remove_all(base);
  auto csv_of = [&](const std::string& name, const std::string& extra) {
    const fs::path out = base / name;
    const Result r = run("--dataset " + lfpw.string() +
                         " --limit 3 --no-face-free --no-peers --preset default --gallery 0 " +
                         extra + " --report " + out.string());
    EXPECT_EQ(r.exit_code, 0) << r.all;
    EXPECT_NE(slurp(out / "report.md").find(extra.empty() ? "faces" : "| spoon drawn "),
              std::string::npos);
    return slurp(out / "faces_lfpw_300w_sample_superviseddescent.csv");
  };
  const std::string plain = csv_of("plain", ""), a = csv_of("a", "--spoon"),
                    b = csv_of("b", "--spoon");
  fs::remove_all(base);
  auto count = [](const std::string& s, const std::string& what) {
    std::size_t n = 0;
    for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count(a, "spoon drawn"), 3u) << a;
  EXPECT_EQ(count(plain, "spoon drawn"), 0u) << plain;
  // The same spoons: the same detections, timings aside (column default_ms).
  auto without_times = [](const std::string& csv) {
    std::istringstream in(csv);
    std::string line, out, header;
    std::getline(in, header);
    const int ms_col = csv_column(header, "default_ms");
    EXPECT_GT(ms_col, 0) << header;
    while (std::getline(in, line)) {
      std::vector<std::string> cells = csv_fields(line);
      if (ms_col >= 0 && cells.size() > static_cast<std::size_t>(ms_col))
        cells[static_cast<std::size_t>(ms_col)].clear();
      for (const auto& c : cells) out += c + ",";
      out += "\n";
    }
    return out;
  };
  EXPECT_EQ(without_times(a), without_times(b));
  EXPECT_NE(without_times(a), without_times(plain));  // the detector saw the spoon
}

TEST(EvaluateCli, WritesTheReportForASmallRealRun) {
  const fs::path lfpw = fs::path(MEALASSIST_SHARED_DATA) / "lfpw_300w_sample_superviseddescent";
  if (!fs::exists(lfpw)) GTEST_SKIP() << "shared data absent: " << lfpw;
  const fs::path out = fs::temp_directory_path() / "mealassist_eval_cli_report";
  fs::remove_all(out);
  // An earlier run's files go, the user's own files stay.
  fs::create_directories(out / "gallery");
  fs::create_directories(out / "plots");
  for (const char* f : {"report.md", "faces_gone_folder.csv", "gallery/gone_folder_thesis_3.jpg",
                        "plots/gone_folder_mouth_ced.png", "notes.txt", "gallery/mine.jpg",
                        "plots/mine.png", "faces.txt"})
    std::ofstream(out / f) << "x";
  const Result r = run("--dataset " + lfpw.string() +
                       " --limit 2 --no-face-free --gallery 1 --report " + out.string());
  ASSERT_EQ(r.exit_code, 0) << r.all;
  for (const char* f : {"faces_gone_folder.csv", "gallery/gone_folder_thesis_3.jpg",
                        "plots/gone_folder_mouth_ced.png"})
    EXPECT_FALSE(fs::exists(out / f)) << f;
  for (const char* f : {"notes.txt", "gallery/mine.jpg", "plots/mine.png", "faces.txt"})
    EXPECT_TRUE(fs::exists(out / f)) << f;
  const std::string md = slurp(out / "report.md");
  EXPECT_NE(md.find("Folder `lfpw_300w_sample_superviseddescent` (2 faces"), std::string::npos)
      << md;
  // The built-in model was trained on this folder: its figures are marked in-sample.
  EXPECT_NE(md.find("- `default`: in-sample (the shipped model was trained on these faces)"),
            std::string::npos)
      << md;
  // Each method's own open / closed answer with the clear cases: every method has a row.
  const size_t ans = md.find("Each method's own open / closed answer");
  ASSERT_NE(ans, std::string::npos) << md;
  const std::string ans_table = md.substr(ans, md.find("\n\n", md.find("| method", ans)) - ans);
  for (const char* m : {"\n| `thesis` ", "\n| `default` ", "\n| `dlib-hog68` "})
    EXPECT_NE(ans_table.find(m), std::string::npos) << m << "\n" << ans_table;
  // The opening's error by condition, for the two methods that measure it.
  const size_t oc = md.find("### Mouth opening by condition");
  ASSERT_NE(oc, std::string::npos) << md;
  const std::string oc_table = md.substr(oc, md.find("\n#", oc + 1) - oc);
  for (const char* m :
       {"`default` median / p90 (measured)", "`dlib-hog68` median / p90 (measured)"})
    EXPECT_NE(oc_table.find(m), std::string::npos) << m << "\n" << oc_table;
  EXPECT_EQ(oc_table.find("`thesis`"), std::string::npos) << oc_table;  // no opening to measure
  // Not a terminal: one progress line for the folder, and the run time rounded.
  size_t lines = 0;
  for (size_t at = r.all.find("lfpw_300w_sample_superviseddescent ["); at != std::string::npos;
       at = r.all.find("lfpw_300w_sample_superviseddescent [", at + 1))
    ++lines;
  EXPECT_EQ(lines, 1u) << r.all;
  EXPECT_EQ(r.all.find('\r'), std::string::npos);
  const size_t rt = r.all.find("and report.html (");
  ASSERT_NE(rt, std::string::npos) << r.all;
  const std::string took = r.all.substr(rt + 17, r.all.find(')', rt) - rt - 17);
  EXPECT_LE(took.size(), 6u) << took;  // "51 s", "5.1 s", "0.42 s"
  // Markdown tables: every line of a table as wide as its header.
  {
    std::istringstream in(md);
    std::string line;
    size_t width = 0;
    const auto shown = [](const std::string& t) {
      size_t n = 0;
      for (char c : t) n += (static_cast<unsigned char>(c) & 0xC0) != 0x80 ? 1 : 0;
      return n;
    };
    while (std::getline(in, line)) {
      if (line.empty() || line[0] != '|') {
        width = 0;
        continue;
      }
      if (width == 0) width = shown(line);
      EXPECT_EQ(shown(line), width) << line;
    }
  }
  for (const char* m : {"`thesis`", "`default`", "`opencv-haar`", "`dlib-hog68`"})
    EXPECT_NE(md.find(m), std::string::npos) << m;
  EXPECT_TRUE(fs::exists(out / "report.html"));
  EXPECT_TRUE(fs::exists(out / "plots" / "lfpw_300w_sample_superviseddescent_nostril_ced.png"));
  EXPECT_TRUE(fs::exists(out / "faces_lfpw_300w_sample_superviseddescent.csv"));
  {
    // Per face: the default preset's opening and open score, and the truth's opening (from its
    // 68 points), numbers on a face the preset found.
    std::istringstream csv(slurp(out / "faces_lfpw_300w_sample_superviseddescent.csv"));
    std::string header, row;
    ASSERT_TRUE(std::getline(csv, header));
    const int found = csv_column(header, "default_found"),
              opening = csv_column(header, "default_opening"),
              score = csv_column(header, "default_open_score"),
              truth = csv_column(header, "truth_opening");
    ASSERT_GE(found, 0) << header;
    ASSERT_GE(opening, 0) << header;
    ASSERT_GE(score, 0) << header;
    ASSERT_GE(truth, 0) << header;
    int rows = 0, measured = 0;
    while (std::getline(csv, row)) {
      const std::vector<std::string> f = csv_fields(row);
      ++rows;
      ASSERT_GT(f.size(), static_cast<std::size_t>(truth)) << row;
      const double t = std::stod(f[static_cast<std::size_t>(truth)]);
      EXPECT_TRUE(t >= 0.0 && t < 1.0) << row;
      if (f[static_cast<std::size_t>(found)] == "1" &&
          !f[static_cast<std::size_t>(opening)].empty()) {
        const double o = std::stod(f[static_cast<std::size_t>(opening)]);
        EXPECT_TRUE(o >= 0.0 && o <= 1.0) << row;
        EXPECT_LT(std::abs(o - t), 0.3) << row;
        EXPECT_FALSE(f[static_cast<std::size_t>(score)].empty()) << row;
        ++measured;
      }
    }
    EXPECT_GT(rows, 0);
    EXPECT_GT(measured, 0);
  }
  // --set reaches the preset: a face threshold no face passes finds none.
  const Result none =
      run("--dataset " + lfpw.string() + " --limit 2 --no-face-free --no-peers --preset default " +
          "--gallery 0 --set align_face_margin=100 --report " + out.string());
  ASSERT_EQ(none.exit_code, 0) << none.all;
  EXPECT_FALSE(fs::exists(out / "gallery" / "lfpw_300w_sample_superviseddescent_thesis_1.jpg"));
  EXPECT_TRUE(fs::exists(out / "notes.txt"));
  const std::string md2 = slurp(out / "report.md");
  EXPECT_NE(md2.find("| `default+set` | 0.0 % (0/2)"), std::string::npos)
      << md2;  // not called `default`
  fs::remove_all(out);
}
