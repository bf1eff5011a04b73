// The run configuration reader (app/run_config.hpp, parse_run_config: TOML over the defaults,
// every key checked against its range).
#include <cstddef>
#include <cstdint>

#include "fuzz_common.hpp"
#include "mealassist/app/run_config.hpp"
#include "mealassist/common/error.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t n) {
  using namespace mealassist;
  try {
    const app::RunConfig c = app::parse_run_config(fuzz::text_of(data, n), "fuzz.toml");
    app::validate(c);
  } catch (const Error&) {
  }
  return 0;
}
