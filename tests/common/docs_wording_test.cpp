// The user-facing documents (README.md, CHANGELOG.md, docs/*.md) describe the software, not how
// it was made: no references to work sessions, tracker issues or turns. Each pattern below is
// one such phrase; a hit names the file, the line and the text.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

namespace {

namespace fs = std::filesystem;

struct Pattern {
  const char* what;
  std::regex re;
};

const std::vector<Pattern>& patterns() {
  static const auto flags = std::regex::ECMAScript | std::regex::icase;
  static const std::vector<Pattern> p = {
      {"a numbered session", std::regex(R"(\bsessions?\s+\d)", flags)},
      {"a session named",
       std::regex(R"(\b(this|that|last|next|previous|earlier|later) session\b)", flags)},
      {"a session's", std::regex(R"(\bsession's\b)", flags)},
      {"a numbered issue", std::regex(R"(\bissues?\s*#?\s*\d)", flags)},
      {"a later issue",
       std::regex(R"(\b(later|future|next|another|earlier|previous) issues?\b)", flags)},
      {"the issue's", std::regex(R"(\bissue's\b)", flags)},
      {"a named turn", std::regex(R"(\b(this|that|last|next) turn\b)", flags)},
      {"once something lands", std::regex(R"(\bonce (the|it|this) (\w+ )?lands\b)", flags)},
  };
  return p;
}

struct Hit {
  std::string where;
  std::string what;
  std::string text;
};

std::vector<Hit> scan_text(const std::string& name, std::istream& in) {
  std::vector<Hit> hits;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    for (const auto& p : patterns()) {
      std::smatch m;
      if (std::regex_search(line, m, p.re))
        hits.push_back({name + ":" + std::to_string(n), p.what, m.str(0)});
    }
  }
  return hits;
}

std::vector<fs::path> documents() {
  const fs::path root = MEALASSIST_SOURCE_DIR;
  std::vector<fs::path> files = {root / "README.md", root / "CHANGELOG.md"};
  for (const auto& e : fs::directory_iterator(root / "docs"))
    if (e.is_regular_file() && e.path().extension() == ".md") files.push_back(e.path());
  std::sort(files.begin() + 2, files.end());
  return files;
}

std::vector<Hit> scan_string(const std::string& text) {
  std::istringstream in(text);
  return scan_text("text", in);
}

TEST(DocsWording, PatternsCatchProcessWording) {
  // The samples are split into adjacent literals so that a search of the sources for such
  // wording does not find them here.
  for (const char* bad : {"measured in ses"
                          "sion 6",
                          "Ses"
                          "sions 4 and 5",
                          "in this ses"
                          "sion",
                          "ses"
                          "sion's last run",
                          "Targets (is"
                          "sue 3)",
                          "see is"
                          "sue #12",
                          "the is"
                          "sue's targets",
                          "a later is"
                          "sue adds it",
                          "done this tu"
                          "rn",
                          "once the controller la"
                          "nds",
                          "Is"
                          "sue 5: speed"}) {
    EXPECT_FALSE(scan_string(bad).empty()) << bad;
  }
}

TEST(DocsWording, PatternsLeaveOrdinaryWordsAlone) {
  for (const char* ok : {"the servo issues a reply", "a known issue with the driver",
                         "a turn of 30 deg", "the spoon lands in the mouth", "session-free",
                         "Targets, preset `default`", "the issue of light"}) {
    EXPECT_TRUE(scan_string(ok).empty()) << ok;
  }
}

TEST(DocsWording, DocumentsDescribeTheSoftwareOnly) {
  const auto files = documents();
  ASSERT_GE(files.size(), 3u) << "README.md, CHANGELOG.md and docs/*.md expected under "
                              << MEALASSIST_SOURCE_DIR;
  for (const auto& f : files) {
    std::ifstream in(f);
    ASSERT_TRUE(in) << "cannot read " << f;
    for (const auto& h : scan_text(fs::relative(f, MEALASSIST_SOURCE_DIR).string(), in))
      ADD_FAILURE() << h.where << ": " << h.what << ": \"" << h.text << "\"";
  }
}

}  // namespace
