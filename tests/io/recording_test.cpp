// The recording format (io/recording.hpp): the writer's slots drop and count instead of
// queueing, every written pair reads back bit for bit with its timestamp and truth, and a
// cut-off or foreign folder is read up to where it ends or refused with a message.
#include "mealassist/io/recording.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <string>

#include "common/temp_dir.hpp"
#include "mealassist/common/error.hpp"

namespace fs = std::filesystem;
using namespace mealassist;

namespace {

class Recording : public test::TempDirTest {
 protected:
  Recording() : TempDirTest("recording") {}
  io::RecordingWriterOptions options(int slots, bool wait) const {
    io::RecordingWriterOptions o;
    o.dir = (dir_ / "rec").string();
    o.slots = slots;
    o.wait_when_full = wait;
    o.source = "test pattern";
    o.size = {64, 48};
    o.period_s = 0.04;
    o.threads = 1;  // the index in frame order, for the tests that cut it
    return o;
  }
  static io::StereoFrame frame(int i) {
    io::StereoFrame f;
    f.left = cv::Mat(48, 64, CV_8UC3);
    f.right = cv::Mat(48, 64, CV_8UC3);
    cv::randu(f.left, cv::Scalar::all(0), cv::Scalar::all(255));
    cv::randu(f.right, cv::Scalar::all(0), cv::Scalar::all(255));
    f.index = i * 2;  // gaps, as a source that lost pairs gives
    f.t_s = 0.04 * i + 1e-12 * i;
    f.has_truth = true;
    f.truth.opening_ratio = 0.1 * i;
    f.truth.mouth_open = i % 2 == 1;
    f.truth.face_visible = true;
    f.truth.mouth_rig_mm = {1.0 / 3.0, -80.0 - i, 505.0 + 0.1 * i};
    return f;
  }
};

TEST_F(Recording, EveryWrittenPairReadsBackBitForBitWithItsTimeAndTruth) {
  std::vector<io::StereoFrame> frames;
  {
    io::RecordingWriter w(options(4, true));
    for (int i = 0; i < 12; ++i) {
      frames.push_back(frame(i));
      EXPECT_TRUE(w.push(frames.back()));
    }
    const io::RecordingStatus st = w.finish();
    EXPECT_EQ(st.written, 12);
    EXPECT_EQ(st.dropped, 0);
    EXPECT_EQ(st.write_errors, 0);
  }
  io::RecordingSource src((dir_ / "rec").string());
  EXPECT_TRUE(src.info().complete);
  EXPECT_EQ(src.size(), cv::Size(64, 48));
  EXPECT_DOUBLE_EQ(src.period_s(), 0.04);
  io::StereoFrame f;
  for (const io::StereoFrame& want : frames) {
    ASSERT_TRUE(src.next(f));
    EXPECT_EQ(f.index, want.index);
    EXPECT_EQ(f.t_s, want.t_s);  // exact: timestamps are kept to the last bit
    EXPECT_EQ(cv::norm(f.left, want.left, cv::NORM_INF), 0.0);
    EXPECT_EQ(cv::norm(f.right, want.right, cv::NORM_INF), 0.0);
    EXPECT_TRUE(f.has_truth);
    EXPECT_EQ(f.truth.opening_ratio, want.truth.opening_ratio);
    EXPECT_EQ(f.truth.mouth_open, want.truth.mouth_open);
    EXPECT_EQ(f.truth.mouth_rig_mm.x_mm, want.truth.mouth_rig_mm.x_mm);
    EXPECT_EQ(f.truth.mouth_rig_mm.z_mm, want.truth.mouth_rig_mm.z_mm);
  }
  EXPECT_FALSE(src.next(f));
  EXPECT_EQ(src.end_note(), "");
}

TEST_F(Recording, AFullWriterDropsAndCountsPairsInsteadOfQueueingThem) {
  io::RecordingWriter w(options(2, false));
  const io::StereoFrame f = frame(1);
  int accepted = 0;
  for (int i = 0; i < 200; ++i) {
    io::StereoFrame g = f;
    g.index = i;
    g.t_s = i * 0.04;
    accepted += w.push(g) ? 1 : 0;
  }
  const io::RecordingStatus st = w.finish();
  EXPECT_EQ(st.pushed, 200);
  EXPECT_GT(st.dropped, 0);
  EXPECT_EQ(st.written + st.dropped + st.write_errors, 200);
  EXPECT_EQ(accepted, st.written);
  io::RecordingSource src((dir_ / "rec").string());
  EXPECT_EQ(static_cast<int>(src.pairs()), st.written);
}

TEST_F(Recording, TwoWriterThreadsGiveTheSamePairsInFrameOrder) {
  io::RecordingWriterOptions o = options(6, true);
  o.threads = 2;
  std::vector<io::StereoFrame> frames;
  {
    io::RecordingWriter w(o);
    for (int i = 0; i < 30; ++i) {
      frames.push_back(frame(i));
      w.push(frames.back());
    }
  }
  io::RecordingSource src(o.dir);
  io::StereoFrame f;
  for (const io::StereoFrame& want : frames) {
    ASSERT_TRUE(src.next(f));
    EXPECT_EQ(f.index, want.index);
    EXPECT_EQ(cv::norm(f.left, want.left, cv::NORM_INF), 0.0);
  }
  EXPECT_FALSE(src.next(f));
}

TEST_F(Recording, RefusesAFolderThatAlreadyHoldsARecording) {
  { io::RecordingWriter w(options(2, true)); }
  EXPECT_THROW(io::RecordingWriter w(options(2, true)), IoError);
}

TEST_F(Recording, ACutOffIndexReplaysUpToItsLastCompleteLine) {
  {
    io::RecordingWriter w(options(4, true));
    for (int i = 0; i < 10; ++i) w.push(frame(i));
  }
  const fs::path index = dir_ / "rec" / "frames.csv";
  std::string text;
  {
    std::ifstream in(index);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  // Keep the header and 6 lines, then half of the 7th.
  std::size_t pos = 0;
  for (int k = 0; k < 7; ++k) pos = text.find('\n', pos) + 1;
  const std::size_t next = text.find('\n', pos);
  std::ofstream(index, std::ios::trunc) << text.substr(0, pos + (next - pos) / 2);
  io::RecordingSource src((dir_ / "rec").string());
  EXPECT_EQ(src.pairs(), 6u);
  io::StereoFrame f;
  int n = 0;
  while (src.next(f)) ++n;
  EXPECT_EQ(n, 6);
  EXPECT_NE(src.end_note().find("cut off"), std::string::npos) << src.end_note();
  EXPECT_NE(src.end_note().find("frame 10"), std::string::npos) << src.end_note();
}

TEST_F(Recording, APartialLastPngEndsTheReplayThereWithANote) {
  {
    io::RecordingWriter w(options(4, true));
    for (int i = 0; i < 8; ++i) w.push(frame(i));
  }
  const fs::path png = dir_ / "rec" / "frames" / "000010_R.png";  // the 6th pair (index 10)
  const auto size = fs::file_size(png);
  fs::resize_file(png, size / 2);
  io::RecordingSource src((dir_ / "rec").string());
  io::StereoFrame f;
  int n = 0;
  while (src.next(f)) ++n;
  EXPECT_EQ(n, 5);
  EXPECT_NE(src.end_note().find("000010_R.png"), std::string::npos) << src.end_note();
  EXPECT_NE(src.end_note().find("replayed up to frame 8"), std::string::npos) << src.end_note();
}

TEST_F(Recording, AFolderThatIsNoRecordingIsRefusedWithAMessage) {
  const fs::path d = dir_ / "x";
  fs::create_directories(d);
  auto message = [&] {
    try {
      io::RecordingSource src(d.string());
    } catch (const IoError& e) {
      return std::string(e.what());
    }
    return std::string("(accepted)");
  };
  EXPECT_NE(message().find("no recording.json"), std::string::npos) << message();
  std::ofstream(d / "recording.json") << "\x89PNG garbage {{{";
  EXPECT_NE(message().find("not a readable recording manifest"), std::string::npos) << message();
  std::ofstream(d / "recording.json", std::ios::trunc)
      << R"({"format": "something-else", "version": 1})";
  EXPECT_NE(message().find("not a mealassist recording"), std::string::npos) << message();
  std::ofstream(d / "recording.json", std::ios::trunc)
      << R"({"format": "mealassist-recording", "version": 1, "width_px": 64, "height_px": 48, "period_s": 0.04})";
  EXPECT_NE(message().find("no index"), std::string::npos) << message();
  std::ofstream(d / "frames.csv") << "1,2,3\nnonsense\n";
  EXPECT_NE(message().find("no complete frame pair"), std::string::npos) << message();
  std::ofstream(d / "recording.json", std::ios::trunc)
      << R"({"format": "mealassist-recording", "version": 1, "width_px": -4, "height_px": 48, "period_s": 0.04})";
  EXPECT_NE(message().find("out of range"), std::string::npos) << message();
}

TEST(RecordingIndex, LinesRoundTripAndPartialLinesAreRefused) {
  io::SceneTruth tr;
  tr.opening_ratio = 0.123456789012345678;
  tr.mouth_rig_mm = {-1.5, -80.25, 505.125};
  const std::string line = io::recording_index_line(42, 1.0 / 3.0, true, true, tr);
  std::int64_t index = 0;
  double t = 0;
  bool corrupt = false, has_truth = false;
  io::SceneTruth back;
  ASSERT_TRUE(io::parse_recording_index_line(line, index, t, corrupt, has_truth, back));
  EXPECT_EQ(index, 42);
  EXPECT_EQ(t, 1.0 / 3.0);
  EXPECT_TRUE(corrupt);
  EXPECT_EQ(back.opening_ratio, tr.opening_ratio);
  // A line cut before its last field is refused (a cut inside the last field is caught by the
  // missing newline: RecordingSource only reads complete lines).
  for (std::size_t cut = 1; cut < line.size(); ++cut) {
    if (std::count(line.begin(), line.begin() + static_cast<long>(cut), ',') < 10) {
      EXPECT_FALSE(
          io::parse_recording_index_line(line.substr(0, cut), index, t, corrupt, has_truth, back))
          << cut;
    }
  }
}

}  // namespace
