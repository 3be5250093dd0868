// HOVERLAB_CHECK and InternalError: the check stays on in this build (the
// tests are built like the product, Release with NDEBUG), throws an
// InternalError that names the condition as written, the file (without the
// checkout path), the line and the message, and costs one evaluation of the
// condition when it holds. The product's own checks are exercised where their
// functions are tested (mass_properties_test, linear_model_test, ...).
#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <type_traits>

#include "common/errors.h"

namespace hoverlab {
namespace {

static_assert(std::is_base_of_v<std::logic_error, InternalError>,
              "a broken precondition is a logic error");
static_assert(!std::is_base_of_v<std::runtime_error, InternalError>,
              "and not a runtime error, so that no handler of bad input takes it for one");

constexpr int kCheckLine = __LINE__ + 3;  // the line of the check in HalfOfEven
int HalfOfEven(int value, int& evaluations) {
  // The comparison counts its evaluations so that the test sees how often it runs.
  HOVERLAB_CHECK((++evaluations, value % 2 == 0), "the value is even");
  return value / 2;
}

InternalError CaughtFrom(int value) {
  int evaluations = 0;
  try {
    HalfOfEven(value, evaluations);
  } catch (const InternalError& e) {
    return e;
  }
  ADD_FAILURE() << "HOVERLAB_CHECK did not throw for " << value;
  return InternalError("", "", 0, "");
}

TEST(CheckTest, HoldingConditionIsEvaluatedOnceAndDoesNotThrow) {
  int evaluations = 0;
  EXPECT_EQ(HalfOfEven(8, evaluations), 4);
  EXPECT_EQ(evaluations, 1);
}

// The tests build like the product (Release, NDEBUG), where assert() is silent.
TEST(CheckTest, BrokenConditionThrowsInternalError) {
  int evaluations = 0;
  EXPECT_THROW(HalfOfEven(7, evaluations), InternalError);
  EXPECT_EQ(evaluations, 1);
}

TEST(CheckTest, InternalErrorNamesConditionFileLineAndMessage) {
  const InternalError e = CaughtFrom(7);
  EXPECT_EQ(e.condition(), "(++evaluations, value % 2 == 0)");
  EXPECT_EQ(e.file(), __FILE__);
  EXPECT_TRUE(e.file().ends_with("tests/common/errors_test.cpp")) << e.file();
  EXPECT_EQ(e.file().find(HOVERLAB_SOURCE_DIR), std::string::npos) << "names the checkout: " << e.file();
  EXPECT_EQ(e.line(), kCheckLine);
  EXPECT_EQ(e.message(), "the value is even");
  EXPECT_EQ(std::string(e.what()),
            e.file() + ":" + std::to_string(kCheckLine) +
                ": precondition '(++evaluations, value % 2 == 0)' failed: the value is even");
}

TEST(CheckTest, InternalErrorWithoutMessageEndsAtTheCondition) {
  const InternalError e("n > 0", "model/example.cpp", 12, "");
  EXPECT_EQ(std::string(e.what()), "model/example.cpp:12: precondition 'n > 0' failed");
}

}  // namespace
}  // namespace hoverlab
