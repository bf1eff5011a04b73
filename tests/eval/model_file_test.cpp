// Model files (io/align_model_file.hpp, eval/train.hpp): io::read_align_model /
// eval::write_align_model, the files that `mealassist train --out` writes and
// `detect / evaluate --model` read.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "common/temp_dir.hpp"
#include "mealassist/common/error.hpp"
#include "mealassist/eval/train.hpp"
#include "mealassist/io/align_model_file.hpp"
#include "mealassist/vision/align.hpp"

namespace {

namespace fs = std::filesystem;
using mealassist::ConfigError;
using mealassist::IoError;
using mealassist::vision::AlignModel;

class ModelFile : public mealassist::test::TempDirTest {
 protected:
  ModelFile() : TempDirTest("model_file") {}
};

TEST_F(ModelFile, AMissingFileThrowsAnIoErrorNamingIt) {
  const fs::path missing = dir_ / "no_such_model.bin";
  try {
    (void)mealassist::io::read_align_model(missing);
    FAIL() << "read a missing file";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(missing.string()), std::string::npos) << e.what();
  }
}

TEST_F(ModelFile, AGarbageFileThrowsAConfigErrorNamingIt) {
  const fs::path junk = dir_ / "junk.bin";
  {
    std::ofstream f(junk, std::ios::binary);
    f << "this is not a face alignment model, just some text\n";
  }
  try {
    (void)mealassist::io::read_align_model(junk);
    FAIL() << "parsed garbage";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(junk.string()), std::string::npos) << m;
    EXPECT_NE(m.find("bad magic"), std::string::npos) << m;  // and says what is wrong
  }
  // An empty file and a truncated real model are refused the same way.
  const fs::path empty = dir_ / "empty.bin";
  { std::ofstream f(empty, std::ios::binary); }
  EXPECT_THROW((void)mealassist::io::read_align_model(empty), ConfigError);
  const auto bytes = AlignModel::builtin().serialize();
  const fs::path cut = dir_ / "cut.bin";
  {
    std::ofstream f(cut, std::ios::binary);
    f.write(reinterpret_cast<const char*>(bytes.data()),
            static_cast<std::streamsize>(bytes.size() / 2));
  }
  EXPECT_THROW((void)mealassist::io::read_align_model(cut), ConfigError);
}

TEST_F(ModelFile, DevZeroAFifoAndAnOversizedFileAreRefusedNotReadForever) {
  const fs::path fifo = dir_ / "fifo.bin";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  for (const fs::path& p : {fs::path("/dev/zero"), fifo}) {
    try {
      (void)mealassist::io::read_align_model(p);
      FAIL() << "read " << p;
    } catch (const IoError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(p.string()), std::string::npos) << m;
      EXPECT_NE(m.find("not a regular file"), std::string::npos) << m;
    }
  }
  const fs::path big = dir_ / "big.bin";
  fs::resize_file((std::ofstream(big).close(), big), (256u << 20) + 1);  // sparse
  try {
    (void)mealassist::io::read_align_model(big);
    FAIL() << "read " << big;
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("larger than 256 MiB"), std::string::npos) << e.what();
  }
}

TEST_F(ModelFile, WriteThenReadGivesTheSameModel) {
  AlignModel m = AlignModel::builtin();
  m.face_threshold = 0.375;  // an edit, so the file is not just the built-in one
  m.stages[0].w.edit()[7] = -2.5f;
  const fs::path file = dir_ / "model.bin";
  mealassist::eval::write_align_model(m, file);
  ASSERT_TRUE(fs::exists(file));
  EXPECT_FALSE(fs::exists(file.string() + ".tmp"));  // the temporary file was moved
  EXPECT_EQ(fs::file_size(file), m.serialize().size());
  const AlignModel back = mealassist::io::read_align_model(file);
  EXPECT_EQ(back.serialize(), m.serialize());
  EXPECT_EQ(back.face_threshold, 0.375);
  EXPECT_EQ(back.stages[0].w[7], -2.5f);
  // Writing again over the file replaces it.
  m.face_threshold = -1.0;
  mealassist::eval::write_align_model(m, file);
  EXPECT_EQ(mealassist::io::read_align_model(file).face_threshold, -1.0);
}

TEST_F(ModelFile, WritingIntoAMissingFolderThrowsAnIoErrorNamingIt) {
  const fs::path file = dir_ / "no_such_folder" / "model.bin";
  try {
    mealassist::eval::write_align_model(AlignModel::builtin(), file);
    FAIL() << "wrote into a missing folder";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find((dir_ / "no_such_folder").string()), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(file));
}

}  // namespace
