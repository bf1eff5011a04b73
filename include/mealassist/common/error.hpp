// Typed exceptions for setup and I/O errors (per-frame results use reason enums instead).
// Every message is meant for the user: it names the file, device or value that is wrong.
#pragma once

#include <stdexcept>
#include <string>

namespace mealassist {

/// Base of every error mealassist throws on purpose.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Bad command-line usage (unknown flag, missing value). The CLI exits with code 2.
class UsageError : public Error {
 public:
  using Error::Error;
};

/// A configuration or calibration file that is missing, malformed or out of range.
class ConfigError : public Error {
 public:
  using Error::Error;
};

/// A file that cannot be read or written, or whose content is not what was expected.
class IoError : public Error {
 public:
  using Error::Error;
};

/// A device (camera, serial port, servo) that is missing, silent or answers wrongly.
class DeviceError : public Error {
 public:
  using Error::Error;
};

}  // namespace mealassist
