// SimBoard: a SimDevice served on a pseudo-terminal by one background thread.
#include "mealassist/servo/sim_board.hpp"

#include <fcntl.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <termios.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>

#include "mealassist/common/error.hpp"

namespace mealassist::servo {

SimBoard::SimBoard(SimConfig config, std::function<double()> clock)
    : device_(std::move(config)), t0_(std::chrono::steady_clock::now()), clock_(std::move(clock)) {
  master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (master_ < 0)
    throw DeviceError(std::string("simulated board: posix_openpt failed: ") + std::strerror(errno));
  char name[128];
  if (::grantpt(master_) != 0 || ::unlockpt(master_) != 0 ||
      ::ptsname_r(master_, name, sizeof name) != 0) {
    const int e = errno;
    ::close(master_);
    throw DeviceError(std::string("simulated board: cannot set up the pseudo-terminal: ") +
                      std::strerror(e));
  }
  path_ = name;
  // Keep the slave open (so the master never sees a hang-up between clients) and raw from the
  // start (so nothing is echoed or translated before the driver configures the port).
  slave_keepalive_ = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  termios tio{};
  if (slave_keepalive_ < 0 || ::tcgetattr(slave_keepalive_, &tio) != 0) {
    const int e = errno;
    if (slave_keepalive_ >= 0) ::close(slave_keepalive_);
    ::close(master_);
    throw DeviceError("simulated board: cannot open " + path_ + ": " + std::strerror(e));
  }
  ::cfmakeraw(&tio);
  ::tcsetattr(slave_keepalive_, TCSANOW, &tio);
  wake_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_ < 0) {
    ::close(slave_keepalive_);
    ::close(master_);
    throw DeviceError("simulated board: eventfd failed");
  }
  ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
  thread_ = std::thread([this] { run(); });
}

SimBoard::~SimBoard() {
  running_ = false;
  const std::uint64_t one = 1;
  [[maybe_unused]] auto n = ::write(wake_, &one, sizeof one);
  if (thread_.joinable()) thread_.join();
  ::close(wake_);
  ::close(slave_keepalive_);
  ::close(master_);
}

double SimBoard::now_s() const {
  if (clock_) return clock_();
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
}

void SimBoard::run() {
  std::vector<SimDevice::Output> queue;  // kept in send-time order
  std::uint8_t buf[4096];
  while (running_) {
    double wait_s = 0.05;
    if (!queue.empty()) wait_s = std::max(0.0, queue.front().at_s - now_s());
    pollfd fds[2] = {{master_, POLLIN, 0}, {wake_, POLLIN, 0}};
    const auto ns = static_cast<long long>(wait_s * 1e9);
    const timespec ts{static_cast<time_t>(ns / 1000000000LL), static_cast<long>(ns % 1000000000LL)};
    const int r = ::ppoll(fds, 2, &ts, nullptr);
    if (r < 0 && errno != EINTR) break;
    if (fds[1].revents & POLLIN) break;
    if (r > 0 && (fds[0].revents & POLLIN)) {
      const ssize_t got = ::read(master_, buf, sizeof buf);
      if (got > 0) {
        std::vector<SimDevice::Output> outs;
        {
          std::lock_guard<std::mutex> lock(mutex_);
          outs = device_.feed(Bytes(buf, buf + got), now_s());
        }
        for (auto& o : outs) {
          auto at =
              std::upper_bound(queue.begin(), queue.end(), o.at_s,
                               [](double t, const SimDevice::Output& q) { return t < q.at_s; });
          queue.insert(at, std::move(o));
        }
      }
    } else if (r > 0 && (fds[0].revents & (POLLHUP | POLLERR))) {
      // Cannot happen while the keep-alive slave is open; avoid spinning if it does.
      ::usleep(1000);
    }
    const double now = now_s();
    while (!queue.empty() && queue.front().at_s <= now) {
      const Bytes& b = queue.front().bytes;
      std::size_t done = 0;
      while (done < b.size()) {
        const ssize_t n = ::write(master_, b.data() + done, b.size() - done);
        if (n < 0) {
          if (errno == EINTR || errno == EAGAIN) {
            ::usleep(100);
            continue;
          }
          break;
        }
        done += static_cast<std::size_t>(n);
      }
      queue.erase(queue.begin());
    }
  }
}

void SimBoard::inject(const SimFault& fault) {
  std::lock_guard<std::mutex> lock(mutex_);
  device_.inject(fault);
}
void SimBoard::clear_faults() {
  std::lock_guard<std::mutex> lock(mutex_);
  device_.clear_faults();
}
int SimBoard::position(int id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return device_.position(id, now_s());
}
std::uint64_t SimBoard::frames_received() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return device_.frames_received();
}

int SimBoard::target(int id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return device_.target(id);
}
bool SimBoard::is_free(int id) const {
  std::lock_guard<std::mutex> lock(mutex_);
  return device_.is_free(id);
}
std::vector<Bytes> SimBoard::frames() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return device_.frames();
}

}  // namespace mealassist::servo
