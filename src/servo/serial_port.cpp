// TermiosSerialPort on termios2 (TCGETS2/TCSETS2 + BOTHER), so the ICS rates 625000 and
// 1250000 work without the old ASYNC_SPD_CUST divisor trick. This file must not include
// <termios.h> (its struct termios clashes with the kernel's in <asm/termbits.h>).
#include "mealassist/servo/serial_port.hpp"

#include <asm/ioctls.h>
#include <asm/termbits.h>
#include <fcntl.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "mealassist/common/error.hpp"

extern "C" int ioctl(int fd, unsigned long request, ...) noexcept;

namespace mealassist::servo {
namespace {

std::string why(int err) { return std::strerror(err); }

[[noreturn]] void throw_open_error(const std::string& path, int err) {
  switch (err) {
    case ENOENT:
      throw DeviceError("serial port " + path +
                        " does not exist: is the USB adapter plugged in (and, for KONDO's adapter, "
                        "is ftdi_sio bound to 165C:0008)? see docs/hardware.md");
    case EACCES:
    case EPERM:
      throw DeviceError("permission denied opening serial port " + path +
                        ": add your user to the dialout group (sudo usermod -aG dialout $USER, "
                        "then log in again) or install packaging/udev/99-mealassist-kondo.rules");
    case EBUSY:
      throw DeviceError("serial port " + path + " is busy (another program has it open)");
    default:
      throw DeviceError("cannot open serial port " + path + ": " + why(err));
  }
}

}  // namespace

TermiosSerialPort::TermiosSerialPort(const std::string& path, int baud) : path_(path), baud_(baud) {
  if (baud <= 0) throw DeviceError("serial port " + path + ": baud rate must be positive");
  fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) throw_open_error(path, errno);
  auto fail = [&](const std::string& msg) {
    ::close(fd_);
    fd_ = -1;
    throw DeviceError(msg);
  };
  if (!::isatty(fd_)) fail(path + " is not a serial port (not a tty)");
  if (::flock(fd_, LOCK_EX | LOCK_NB) != 0)
    fail("serial port " + path + " is in use by another process (flock: " + why(errno) + ")");

  struct termios2 tio {};
  if (ioctl(fd_, TCGETS2, &tio) != 0)
    fail("serial port " + path + ": TCGETS2 failed: " + why(errno));
  // Raw 8E1: no input/output processing, no echo, no flow control.
  tio.c_iflag &= ~static_cast<tcflag_t>(IGNBRK | BRKINT | PARMRK | ISTRIP | INLCR | IGNCR | ICRNL |
                                        IXON | IXOFF | IXANY | IGNPAR);
  tio.c_iflag |= INPCK;  // a byte with a parity error reads as 0 and fails the reply checks
  tio.c_oflag &= ~static_cast<tcflag_t>(OPOST);
  tio.c_lflag &= ~static_cast<tcflag_t>(ECHO | ECHONL | ICANON | ISIG | IEXTEN);
  tio.c_cflag &=
      ~static_cast<tcflag_t>(CSIZE | PARODD | CSTOPB | CRTSCTS | CBAUD | (CBAUD << IBSHIFT));
  tio.c_cflag |= CS8 | PARENB | CLOCAL | CREAD | BOTHER | (BOTHER << IBSHIFT);
  tio.c_ispeed = static_cast<speed_t>(baud);
  tio.c_ospeed = static_cast<speed_t>(baud);
  tio.c_cc[VMIN] = 0;
  tio.c_cc[VTIME] = 0;
  if (ioctl(fd_, TCSETS2, &tio) != 0)
    fail("serial port " + path + ": cannot set 8E1 at " + std::to_string(baud) +
         " baud: " + why(errno));
  struct termios2 check {};
  if (ioctl(fd_, TCGETS2, &check) == 0 && (check.c_cflag & CBAUD) == BOTHER &&
      check.c_ospeed != tio.c_ospeed) {
    // Some USB-serial drivers round the rate; far off means the adapter cannot do it.
    const double ratio = double(check.c_ospeed) / double(baud);
    if (ratio < 0.97 || ratio > 1.03)
      fail("serial port " + path + " cannot run at " + std::to_string(baud) + " baud (driver set " +
           std::to_string(check.c_ospeed) + ")");
  }
  ioctl(fd_, TCFLSH, TCIOFLUSH);
}

TermiosSerialPort::~TermiosSerialPort() {
  if (fd_ >= 0) ::close(fd_);
}

void TermiosSerialPort::write(const Bytes& frame) {
  std::size_t done = 0;
  while (done < frame.size()) {
    ++write_calls_;
    const ssize_t n = ::write(fd_, frame.data() + done, frame.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      if (errno == EAGAIN) {
        pollfd p{fd_, POLLOUT, 0};
        if (::poll(&p, 1, 100) <= 0)
          throw DeviceError("serial port " + path_ + ": write timed out");
        continue;
      }
      throw DeviceError("serial port " + path_ + ": write failed: " + why(errno));
    }
    done += static_cast<std::size_t>(n);
  }
}

Bytes TermiosSerialPort::read(std::size_t n, std::chrono::microseconds timeout) {
  using clock = std::chrono::steady_clock;
  const auto deadline = clock::now() + timeout;
  Bytes out;
  out.reserve(n);
  std::uint8_t buf[256];
  while (out.size() < n) {
    const auto left =
        std::chrono::duration_cast<std::chrono::microseconds>(deadline - clock::now());
    if (left.count() <= 0) break;
    pollfd p{fd_, POLLIN, 0};
    const timespec ts{static_cast<time_t>(left.count() / 1000000),
                      static_cast<long>((left.count() % 1000000) * 1000)};
    const int r = ::ppoll(&p, 1, &ts, nullptr);
    if (r < 0) {
      if (errno == EINTR) continue;
      throw DeviceError("serial port " + path_ + ": poll failed: " + why(errno));
    }
    if (r == 0) break;
    if (p.revents & (POLLERR | POLLNVAL))
      throw DeviceError("serial port " + path_ + " failed (unplugged?)");
    const std::size_t want = std::min(n - out.size(), sizeof buf);
    const ssize_t got = ::read(fd_, buf, want);
    if (got < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      throw DeviceError("serial port " + path_ + ": read failed: " + why(errno) + " (unplugged?)");
    }
    if (got == 0) {
      if (p.revents & POLLHUP) throw DeviceError("serial port " + path_ + " hung up (unplugged?)");
      continue;
    }
    out.insert(out.end(), buf, buf + got);
  }
  return out;
}

void TermiosSerialPort::flush_input() {
  if (ioctl(fd_, TCFLSH, TCIFLUSH) != 0)
    throw DeviceError("serial port " + path_ + ": flush failed: " + why(errno));
}

}  // namespace mealassist::servo
