// Runs the built `mealassist` CLI (MEALASSIST_BINARY) for end-to-end tests: stdout and stderr
// captured separately and interleaved, exit code or terminating signal, a timeout so a hung
// command fails its test instead of hanging CTest. Header-only, POSIX (fork / exec / poll).
//
//   const auto r = mealassist::test::run_cli("detect --sample --out " + dir.string());
//   ASSERT_TRUE(r.exited()) << r.describe();
//   EXPECT_EQ(r.exit_code, 0) << r.err;
#pragma once

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <stdexcept>
#include <string>

namespace mealassist::test {

/// What one run of the CLI did.
struct CliResult {
  int exit_code = -1;      ///< the process's exit status; -1 when it did not exit normally
  int signal = 0;          ///< terminating signal (SIGSEGV, SIGABRT, ...), 0 when it exited
  bool timed_out = false;  ///< killed (SIGKILL) after the timeout
  std::string out;         ///< stdout
  std::string err;         ///< stderr
  std::string all;         ///< stdout and stderr interleaved in the order they arrived
  std::string command;     ///< the shell command that was run

  /// True when the process exited normally (not killed by a signal or the timeout).
  bool exited() const { return signal == 0 && !timed_out; }
  /// One paragraph for test failure messages: command, how it ended, and both streams.
  std::string describe() const {
    std::string s = "command: " + command + "\n";
    if (timed_out)
      s += "timed out (killed)\n";
    else if (signal)
      s += "killed by signal " + std::to_string(signal) + " (" + strsignal(signal) + ")\n";
    else
      s += "exit code " + std::to_string(exit_code) + "\n";
    return s + "stdout:\n" + out + "\nstderr:\n" + err;
  }
};

/// Quotes one argument for the shell ('...' with embedded quotes escaped).
inline std::string shell_quote(const std::string& arg) {
  std::string q = "'";
  for (char c : arg) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

/// Runs `/bin/sh -c "<MEALASSIST_BINARY> <args>"` (args is a shell fragment: quote paths
/// with shell_quote when they may contain spaces) with stdin from /dev/null. Throws
/// std::runtime_error when the process cannot be started (pipe / fork failure), which
/// GoogleTest reports as a test failure. The command runs in its own process group, which
/// is killed when it outlives timeout.
inline CliResult run_cli(const std::string& args,
                         std::chrono::milliseconds timeout = std::chrono::seconds(60)) {
  CliResult r;
  r.command = std::string(MEALASSIST_BINARY) + (args.empty() ? "" : " " + args);
  int out_pipe[2], err_pipe[2];
  if (::pipe(out_pipe) != 0) throw std::runtime_error(std::string("pipe: ") + strerror(errno));
  if (::pipe(err_pipe) != 0) {
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    throw std::runtime_error(std::string("pipe: ") + strerror(errno));
  }
  const pid_t pid = ::fork();
  if (pid < 0) {
    for (int fd : {out_pipe[0], out_pipe[1], err_pipe[0], err_pipe[1]}) ::close(fd);
    throw std::runtime_error(std::string("fork: ") + strerror(errno));
  }
  if (pid == 0) {  // child: only async-signal-safe calls until exec
    ::setpgid(0, 0);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    ::dup2(out_pipe[1], STDOUT_FILENO);
    ::dup2(err_pipe[1], STDERR_FILENO);
    for (int fd : {out_pipe[0], out_pipe[1], err_pipe[0], err_pipe[1], null_fd})
      if (fd > STDERR_FILENO) ::close(fd);
    ::execl("/bin/sh", "sh", "-c", r.command.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::setpgid(pid, pid);  // also from the parent, so the group exists before any kill
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  pollfd fds[2] = {{out_pipe[0], POLLIN, 0}, {err_pipe[0], POLLIN, 0}};
  std::string* sinks[2] = {&r.out, &r.err};
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  int open_fds = 2;
  char buf[4096];
  while (open_fds > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      r.timed_out = true;
      ::kill(-pid, SIGKILL);
      break;
    }
    const int ready = ::poll(fds, 2, static_cast<int>(left.count()));
    if (ready < 0) {
      if (errno == EINTR) continue;
      break;
    }
    for (int k = 0; k < 2; ++k) {
      if (fds[k].fd < 0 || !(fds[k].revents & (POLLIN | POLLHUP | POLLERR))) continue;
      const ssize_t n = ::read(fds[k].fd, buf, sizeof buf);
      if (n > 0) {
        sinks[k]->append(buf, static_cast<std::size_t>(n));
        r.all.append(buf, static_cast<std::size_t>(n));
      } else if (n == 0 || errno != EINTR) {
        ::close(fds[k].fd);
        fds[k].fd = -1;
        --open_fds;
      }
    }
  }
  for (const pollfd& p : fds)
    if (p.fd >= 0) ::close(p.fd);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status)) {
    r.exit_code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    r.signal = WTERMSIG(status);
  }
  // sh -c reports a child killed by signal N as exit status 128 + N.
  if (!r.timed_out && r.signal == 0 && r.exit_code > 128 && r.exit_code < 128 + 65) {
    r.signal = r.exit_code - 128;
    r.exit_code = -1;
  }
  return r;
}

}  // namespace mealassist::test
