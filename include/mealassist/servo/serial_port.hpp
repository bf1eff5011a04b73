// The serial line under a servo bus: a small interface and the real termios implementation.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "mealassist/servo/protocol.hpp"

namespace mealassist::servo {

/// A byte pipe to a device. Implementations: TermiosSerialPort (real tty or pty) and any
/// test double. Errors of the port itself (unplugged, I/O error) throw DeviceError.
class SerialPort {
 public:
  virtual ~SerialPort() = default;
  /// Sends the whole frame with one write() call (the RCB-4 drops commands whose bytes are
  /// more than 150 us apart); loops only if the kernel accepts part of it.
  virtual void write(const Bytes& frame) = 0;
  /// Reads until `n` bytes came or `timeout` passed; returns what came (possibly fewer).
  virtual Bytes read(std::size_t n, std::chrono::microseconds timeout) = 0;
  /// Discards bytes received but not read yet (stale or late replies).
  virtual void flush_input() = 0;
  /// The device path, for messages.
  virtual const std::string& name() const = 0;
};

/// A real serial port through termios2: raw 8E1, no flow control, any baud rate (the ICS
/// rates 625000 and 1250000 go through BOTHER). Opened exclusively (flock).
class TermiosSerialPort final : public SerialPort {
 public:
  /// Throws DeviceError naming the device when it is missing, not a tty, busy or not
  /// permitted (the message mentions the dialout group and the udev rule).
  TermiosSerialPort(const std::string& path, int baud);
  ~TermiosSerialPort() override;
  TermiosSerialPort(const TermiosSerialPort&) = delete;
  TermiosSerialPort& operator=(const TermiosSerialPort&) = delete;

  void write(const Bytes& frame) override;
  Bytes read(std::size_t n, std::chrono::microseconds timeout) override;
  void flush_input() override;
  const std::string& name() const override { return path_; }
  int baud() const { return baud_; }
  /// Number of write() system calls made so far (one per frame, checked by the tests).
  std::uint64_t write_calls() const { return write_calls_; }

 private:
  std::string path_;
  int baud_;
  int fd_ = -1;
  std::uint64_t write_calls_ = 0;
};

}  // namespace mealassist::servo
