// ArmConfig / MotionLimits from and to JSON.
#include "mealassist/arm/config_json.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "mealassist/common/error.hpp"

namespace mealassist::arm {
namespace {

using nlohmann::json;
using ::testing::HasSubstr;

TEST(ConfigJson, EmptyObjectGivesTheDefaults) {
  const ArmConfig c = arm_config_from_json(json::object());
  EXPECT_EQ(to_json(c), to_json(ArmConfig{}));
  EXPECT_EQ(to_json(motion_limits_from_json(json::object())), to_json(MotionLimits{}));
}

TEST(ConfigJson, RoundTripsEveryField) {
  ArmConfig c;
  c.links = {70.0, 65.0, 90.0};
  c.camera_to_arm = CameraToArm::thesis(380.0);
  c.plane_tolerance_mm = 6.0;
  c.elbow = Elbow::negative_theta2;
  c.joint_limits[1] = {-2.0, 1.5};
  c.servos[2] = ServoJointMap{-1, 0.1, 7530.0, 1700.0};
  c.safe_counts = {4200, 10800};
  const ArmConfig back = arm_config_from_json(json::parse(to_json(c).dump()));
  EXPECT_EQ(to_json(back), to_json(c));
  EXPECT_EQ(back.elbow, Elbow::negative_theta2);
  EXPECT_EQ(back.servos[2].sign, -1);
  EXPECT_EQ(back.safe_counts.min_counts, 4200);
  MotionLimits m;
  m.max_velocity_rad_s = {1.0, 2.0, 3.0};
  m.rate_hz = 100.0;
  EXPECT_EQ(to_json(motion_limits_from_json(json::parse(to_json(m).dump()))), to_json(m));
}

TEST(ConfigJson, PartialObjectChangesOnlyWhatItNames) {
  const ArmConfig c =
      arm_config_from_json(json::parse(R"({"safe_counts": {"max_counts": 10500}})"));
  EXPECT_EQ(c.safe_counts.max_counts, 10500);
  EXPECT_EQ(c.safe_counts.min_counts, 4000);
  EXPECT_EQ(c.links.l3_mm, 85.0);
}

TEST(ConfigJson, BadInputIsAConfigErrorNamingTheKey) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {R"([1, 2])", "arm: must be a JSON object"},
      {R"({"link": {}})", "arm.link: unknown key"},
      {R"({"links": {"l4_mm": 3}})", "arm.links.l4_mm: unknown key"},
      {R"({"links": {"l1_mm": "69"}})", "arm.links.l1_mm: must be a number"},
      {R"({"links": {"l2_mm": -1}})", "l2_mm"},
      {R"({"camera_to_arm": {"rotation": [1, 0, 0]}})",
       "arm.camera_to_arm.rotation: must be an array of 9"},
      {R"({"camera_to_arm": {"rotation": [1,0,0, 0,1,0, 0,0,-1]}})", "determinant"},
      {R"({"elbow": "up"})", "arm.elbow"},
      {R"({"joint_limits": [{}, {}]})", "arm.joint_limits: must be an array of 3"},
      {R"({"joint_limits": [{}, {"min_rad": 1, "max_rad": 0}, {}]})", "joint 2"},
      {R"({"servos": [{}, {"sign": 1.5}, {}]})", "arm.servos[1].sign: must be an integer"},
      {R"({"servos": [{}, {}, {"sign": 0}]})", "sign"},
      {R"({"servos": [{"centre": 7500}, {}, {}]})", "arm.servos[0].centre: unknown key"},
      {R"({"safe_counts": {"min_counts": 3000}})", "safe count range 3000..11000"},
      {R"({"safe_counts": {"max_counts": 99999999999}})", "out of range"},
  };
  for (const auto& [text, part] : cases) {
    try {
      (void)arm_config_from_json(json::parse(text));
      ADD_FAILURE() << text << ": accepted";
    } catch (const ConfigError& e) {
      EXPECT_THAT(std::string(e.what()), HasSubstr(part)) << text;
    }
  }
  EXPECT_THROW((void)motion_limits_from_json(json::parse(R"({"rate_hz": 0})")), ConfigError);
  EXPECT_THROW((void)motion_limits_from_json(json::parse(R"({"max_velocity_rad_s": [1, 2]})")),
               ConfigError);
  EXPECT_THROW((void)motion_limits_from_json(json::parse(R"({"speed": 1})")), ConfigError);
}

}  // namespace
}  // namespace mealassist::arm
