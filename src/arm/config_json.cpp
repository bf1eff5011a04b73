#include "mealassist/arm/config_json.hpp"

#include <array>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <string_view>

#include "mealassist/common/error.hpp"

namespace mealassist::arm {
namespace {

using nlohmann::json;

[[noreturn]] void rethrow_with(const std::string& where, const ConfigError& e) {
  std::string m = e.what();
  if (m.rfind("arm: ", 0) == 0) m.erase(0, 5);
  throw ConfigError("config " + where + ": " + m);
}

[[noreturn]] void bad(const std::string& path, const std::string& what) {
  throw ConfigError("config " + path + ": " + what);
}

void require_object(const json& j, const std::string& path) {
  if (!j.is_object()) bad(path, "must be a JSON object");
}

void only_keys(const json& j, const std::string& path,
               std::initializer_list<std::string_view> keys) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    bool known = false;
    for (std::string_view k : keys) known = known || it.key() == k;
    if (!known) bad(path + "." + it.key(), "unknown key");
  }
}

void read_number(const json& j, const char* key, const std::string& path, double& out) {
  if (!j.contains(key)) return;
  const json& v = j.at(key);
  if (!v.is_number()) bad(path + "." + key, "must be a number");
  out = v.get<double>();
}

void read_int(const json& j, const char* key, const std::string& path, int& out) {
  if (!j.contains(key)) return;
  const json& v = j.at(key);
  if (!v.is_number_integer()) bad(path + "." + key, "must be an integer");
  const auto x = v.get<long long>();
  if (x < -1000000000LL || x > 1000000000LL) bad(path + "." + key, "is out of range");
  out = static_cast<int>(x);
}

template <std::size_t N>
void read_numbers(const json& j, const char* key, const std::string& path,
                  std::array<double, N>& out) {
  if (!j.contains(key)) return;
  const json& v = j.at(key);
  const std::string p = path + "." + key;
  if (!v.is_array() || v.size() != N)
    bad(p, "must be an array of " + std::to_string(N) + " numbers");
  for (std::size_t i = 0; i < N; ++i) {
    if (!v[i].is_number()) bad(p + "[" + std::to_string(i) + "]", "must be a number");
    out[i] = v[i].get<double>();
  }
}

const json* array_of_objects(const json& j, const char* key, const std::string& path) {
  if (!j.contains(key)) return nullptr;
  const json& v = j.at(key);
  if (!v.is_array() || v.size() != static_cast<std::size_t>(kJointCount)) {
    bad(path + "." + key, "must be an array of " + std::to_string(kJointCount) + " objects");
  }
  return &v;
}

// Reads the optional nested object j[key]: it must be an object holding only `keys`; then
// read(object, path) reads its fields.
template <class Read>
void read_object(const json& j, const char* key, const std::string& where,
                 std::initializer_list<std::string_view> keys, Read&& read) {
  if (!j.contains(key)) return;
  const json& o = j.at(key);
  const std::string p = where + "." + key;
  require_object(o, p);
  only_keys(o, p, keys);
  read(o, p);
}

}  // namespace

ArmConfig arm_config_from_json(const json& j, const ArmConfig& base, const std::string& where) {
  require_object(j, where);
  only_keys(j, where,
            {"links", "camera_to_arm", "plane_tolerance_mm", "elbow", "joint_limits", "servos",
             "safe_counts"});
  ArmConfig c = base;
  read_object(j, "links", where, {"l1_mm", "l2_mm", "l3_mm"},
              [&](const json& l, const std::string& p) {
                read_number(l, "l1_mm", p, c.links.l1_mm);
                read_number(l, "l2_mm", p, c.links.l2_mm);
                read_number(l, "l3_mm", p, c.links.l3_mm);
              });
  read_object(j, "camera_to_arm", where, {"rotation", "translation_mm"},
              [&](const json& t, const std::string& p) {
                read_numbers(t, "rotation", p, c.camera_to_arm.rotation);
                read_numbers(t, "translation_mm", p, c.camera_to_arm.translation_mm);
              });
  read_number(j, "plane_tolerance_mm", where, c.plane_tolerance_mm);
  if (j.contains("elbow")) {
    const json& e = j.at("elbow");
    const std::string v = e.is_string() ? e.get<std::string>() : std::string();
    if (v == "positive_theta2") {
      c.elbow = Elbow::positive_theta2;
    } else if (v == "negative_theta2") {
      c.elbow = Elbow::negative_theta2;
    } else {
      bad(where + ".elbow", "must be \"positive_theta2\" or \"negative_theta2\"");
    }
  }
  if (const json* lims = array_of_objects(j, "joint_limits", where)) {
    for (std::size_t i = 0; i < kJointCount; ++i) {
      const std::string p = where + ".joint_limits[" + std::to_string(i) + "]";
      require_object((*lims)[i], p);
      only_keys((*lims)[i], p, {"min_rad", "max_rad"});
      read_number((*lims)[i], "min_rad", p, c.joint_limits[i].min_rad);
      read_number((*lims)[i], "max_rad", p, c.joint_limits[i].max_rad);
    }
  }
  if (const json* servos = array_of_objects(j, "servos", where)) {
    for (std::size_t i = 0; i < kJointCount; ++i) {
      const std::string p = where + ".servos[" + std::to_string(i) + "]";
      const json& s = (*servos)[i];
      require_object(s, p);
      only_keys(s, p, {"sign", "theta_at_centre_rad", "centre_counts", "counts_per_rad"});
      read_int(s, "sign", p, c.servos[i].sign);
      read_number(s, "theta_at_centre_rad", p, c.servos[i].theta_at_centre_rad);
      read_number(s, "centre_counts", p, c.servos[i].centre_counts);
      read_number(s, "counts_per_rad", p, c.servos[i].counts_per_rad);
    }
  }
  read_object(j, "safe_counts", where, {"min_counts", "max_counts"},
              [&](const json& s, const std::string& p) {
                read_int(s, "min_counts", p, c.safe_counts.min_counts);
                read_int(s, "max_counts", p, c.safe_counts.max_counts);
              });
  try {
    validate(c);
  } catch (const ConfigError& e) {
    rethrow_with(where, e);
  }
  return c;
}

MotionLimits motion_limits_from_json(const json& j, const MotionLimits& base,
                                     const std::string& where) {
  require_object(j, where);
  only_keys(j, where,
            {"max_velocity_rad_s", "max_acceleration_rad_s2", "min_duration_s", "rate_hz"});
  MotionLimits m = base;
  read_numbers(j, "max_velocity_rad_s", where, m.max_velocity_rad_s);
  read_numbers(j, "max_acceleration_rad_s2", where, m.max_acceleration_rad_s2);
  read_number(j, "min_duration_s", where, m.min_duration_s);
  read_number(j, "rate_hz", where, m.rate_hz);
  try {
    validate(m);
  } catch (const ConfigError& e) {
    rethrow_with(where, e);
  }
  return m;
}

json to_json(const ArmConfig& c) {
  json j;
  j["links"] = {{"l1_mm", c.links.l1_mm}, {"l2_mm", c.links.l2_mm}, {"l3_mm", c.links.l3_mm}};
  j["camera_to_arm"] = {{"rotation", c.camera_to_arm.rotation},
                        {"translation_mm", c.camera_to_arm.translation_mm}};
  j["plane_tolerance_mm"] = c.plane_tolerance_mm;
  j["elbow"] = c.elbow == Elbow::positive_theta2 ? "positive_theta2" : "negative_theta2";
  j["joint_limits"] = json::array();
  j["servos"] = json::array();
  for (std::size_t i = 0; i < kJointCount; ++i) {
    j["joint_limits"].push_back(
        {{"min_rad", c.joint_limits[i].min_rad}, {"max_rad", c.joint_limits[i].max_rad}});
    j["servos"].push_back({{"sign", c.servos[i].sign},
                           {"theta_at_centre_rad", c.servos[i].theta_at_centre_rad},
                           {"centre_counts", c.servos[i].centre_counts},
                           {"counts_per_rad", c.servos[i].counts_per_rad}});
  }
  j["safe_counts"] = {{"min_counts", c.safe_counts.min_counts},
                      {"max_counts", c.safe_counts.max_counts}};
  return j;
}

json to_json(const MotionLimits& m) {
  return json{{"max_velocity_rad_s", m.max_velocity_rad_s},
              {"max_acceleration_rad_s2", m.max_acceleration_rad_s2},
              {"min_duration_s", m.min_duration_s},
              {"rate_hz", m.rate_hz}};
}

}  // namespace mealassist::arm
