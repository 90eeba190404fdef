#include <swarm/common/types.hpp>
#include <swarm/scenario/outputs.hpp>

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

namespace swarm::scenario {
namespace {

std::string readAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

class Outputs : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("swarm_outputs_test_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(Outputs, NpyStackHeaderHasTheFinalShapeAndCOrderData) {
  const std::string path = (dir_ / "a.npy").string();
  GridField grid(2, 3);
  grid << 1, 2, 3, 4, 5, 6;  // row 0 = smallest y
  {
    NpyStackWriter writer(path, 2, 3);
    writer.append(grid);
    writer.append(grid * 10);
    writer.close();
  }
  const std::string bytes = readAll(path);
  ASSERT_EQ(bytes.size(), 128u + 2 * 6 * sizeof(double));
  EXPECT_EQ(bytes.substr(0, 6), "\x93NUMPY");
  const auto header_length = static_cast<unsigned char>(bytes[8]) | (static_cast<unsigned char>(bytes[9]) << 8);
  EXPECT_EQ(10 + header_length, 128);
  EXPECT_NE(bytes.find("'shape': (2, 2, 3)"), std::string::npos);
  EXPECT_EQ(bytes[127], '\n');
  double values[12];
  std::memcpy(values, bytes.data() + 128, sizeof values);
  EXPECT_EQ(values[0], 1.0);
  EXPECT_EQ(values[3], 4.0);   // second row (larger y) follows the first
  EXPECT_EQ(values[11], 60.0);
}

TEST_F(Outputs, AtomicWriteLeavesNoTemporary) {
  const std::string path = (dir_ / "summary.json").string();
  writeFileAtomically(path, "{}\n");
  EXPECT_EQ(readAll(path), "{}\n");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST_F(Outputs, UnwritableDirectoryIsAClearError) {
  try {
    writeFileAtomically((dir_ / "no" / "such" / "dir" / "x.json").string(), "x");
    FAIL();
  } catch (const std::runtime_error& error) {
    EXPECT_NE(std::string(error.what()).find("no/such/dir"), std::string::npos) << error.what();
  }
}

TEST_F(Outputs, FullDiskStopsWithAMessage) {
  if (!std::filesystem::exists("/dev/full")) GTEST_SKIP() << "/dev/full not available";
  CheckedFile file("/dev/full");
  std::string block(1 << 16, 'x');
  EXPECT_THROW({
    for (int i = 0; i < 64; ++i) file.write(block);
    file.flush();
  }, std::runtime_error);
}

TEST(Json, NumbersRoundTripAndNonFiniteIsNull) {
  EXPECT_EQ(jsonNumber(0.1), "0.1");
  EXPECT_EQ(jsonNumber(1.0 / 3.0), "0.3333333333333333");  // shortest round trip
  EXPECT_EQ(jsonNumber(std::nan("")), "null");
  EXPECT_EQ(jsonString("a\"b\n"), "\"a\\\"b\\n\"");
  JsonObject inner;
  inner.add("physics", 1.5);
  JsonObject outer;
  outer.add("n", 3).add("ok", true).add("profile", inner);
  EXPECT_EQ(outer.str(), "{\n  \"n\": 3,\n  \"ok\": true,\n  \"profile\": {\n    \"physics\": 1.5\n  }\n}");
}

// Issue 17.
TEST_F(Outputs, AFailedRenameLeavesNoTemporary) {
  const std::filesystem::path dir = dir_;
  std::filesystem::create_directories(dir / "summary.json" / "occupied");  // a non-empty directory cannot be replaced
  EXPECT_THROW(writeFileAtomically((dir / "summary.json").string(), "{}"), std::runtime_error);
  EXPECT_FALSE(std::filesystem::exists(dir / "summary.json.tmp"));
}

TEST_F(Outputs, ADanglingSymlinkOutputDirectoryIsNamed) {
  const std::filesystem::path link = dir_ / "dangling_out";
  std::filesystem::create_symlink("/nonexistent/swarm_target", link);
  try {
    makeWritableDirectory(link.string());
    FAIL() << "no error";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find("is a symbolic link to '/nonexistent/swarm_target', which does not exist"),
              std::string::npos)
        << error.what();
  }
}

TEST_F(Outputs, JsonArraysAndEscapesAreRead) {
  const auto scalars = readJsonScalars("{\"a\": [1, \"x\\u0001y\", {\"b\": true}], \"c\": \"\\u00e9\"}");
  ASSERT_TRUE(scalars);
  const std::vector<std::pair<std::string, std::string>> want = {
      {"a[0]", "1"}, {"a[1]", "\"x\x01y"}, {"a[2].b", "true"}, {"c", "\"\xc3\xa9"}};
  EXPECT_EQ(*scalars, want);
}

}  // namespace
}  // namespace swarm::scenario
