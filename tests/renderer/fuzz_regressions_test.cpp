// Inputs the fuzz harnesses found (tests/data/fuzz/<harness>/) that are not
// volume files (those: io_robustness_test.cpp): each is refused with an
// InputError naming the file, or parses, but never throws anything else.
#include <gtest/gtest.h>

#include <fstream>
#include <sstream>

#include "TestSupport.h"
#include "slitview/multiview/Quilt.h"
#include "slitview/renderer/Error.h"
#include "slitview/renderer/TransferFunction.h"

using namespace slitview;
namespace fs = std::filesystem;

TEST(FuzzRegressions, TransferFunctionInputsAreRefusedNamingTheFile) {
  const fs::path dir = test::sourceDir() / "tests" / "data" / "fuzz" / "transfer_function";
  ASSERT_TRUE(fs::is_directory(dir)) << dir;
  int files = 0;
  for (const auto& f : fs::directory_iterator(dir)) {
    ++files;
    // number-overflow.json: a number too large for a double threw
    // nlohmann's out_of_range through TransferFunction::load (exit 4);
    // name-not-a-string.json: "name": 0.0111 threw its type_error.
    try {
      (void)TransferFunction::load(f.path().string());
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(f.path().filename().string()), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      ADD_FAILURE() << f.path() << ": " << typeid(e).name() << ": " << e.what();
    }
  }
  EXPECT_GE(files, 1);
}

TEST(FuzzRegressions, QuiltNamesParseBackOrAreRefused) {
  const fs::path dir = test::sourceDir() / "tests" / "data" / "fuzz" / "quilt_name";
  ASSERT_TRUE(fs::is_directory(dir)) << dir;
  for (const auto& f : fs::directory_iterator(dir)) {
    std::ifstream in(f.path(), std::ios::binary);
    std::stringstream ss;
    ss << in.rdbuf();
    auto q = multiview::parseQuiltName(ss.str());
    if (!q) continue;
    auto back = multiview::parseQuiltName(multiview::quiltFileName("fuzz", q->layout, q->aspect));
    ASSERT_TRUE(back.has_value()) << f.path();
    EXPECT_EQ(back->layout, q->layout) << f.path();
  }
}
