// The simulated KONDO hardware: a product, not a test fake. SimDevice answers byte for byte
// as ICS 3.5 servos behind a USB-ICS adapter (with the adapter's echo and the ID-0 quirk) or
// as an RCB-4HV board would, moves each servo toward its target at the commanded speed, and
// can inject faults. It is pure (time is a parameter). SimBoard puts a SimDevice on a
// pseudo-terminal so the real driver (TermiosSerialPort + IcsBus/Rcb4Bus) talks to it.
#pragma once

#include <array>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "mealassist/servo/protocol.hpp"

namespace mealassist::servo {

/// A fault the simulated hardware injects into its replies.
enum class SimFaultKind : std::uint8_t {
  kNone,
  kSilence,      ///< no reply (ICS: the adapter still echoes)
  kBadChecksum,  ///< RCB-4: SUM off by one; ICS (no checksum): a data byte with its MSB set
  kGarbage,      ///< seeded random bytes instead of the reply (never a valid reply)
  kLate,         ///< the right reply, `delay` late
  kDeadServo,    ///< servo `servo_id` stops answering and obeying (RCB-4: the board NAKs it)
};
std::string_view to_string(SimFaultKind k);
/// "silence", "checksum", "garbage", "late", "dead" -> kind; nullopt otherwise.
std::optional<SimFaultKind> parse_sim_fault(std::string_view text);

struct SimFault {
  SimFaultKind kind = SimFaultKind::kNone;
  int count = -1;  ///< replies affected before it clears itself; -1 = until cleared
  int servo_id =
      -1;  ///< kDeadServo: which servo; other kinds: only replies of this servo (-1 = any)
  std::chrono::milliseconds delay{200};  ///< kLate
};

struct SimConfig {
  Protocol protocol = Protocol::kIcs;
  int baud = 115200;                   ///< only changes the ID-0 quirk (a pty has no baud)
  std::vector<int> ids = {1, 2, 3};    ///< servo IDs present
  int start_counts = 7500;             ///< every servo starts here, free (torque off)
  std::map<int, int> start_positions;  ///< per-ID start position overriding start_counts
  double max_rate_counts_per_s =
      8081.0;                       ///< KRS-6003HV: 60 deg (1778 counts) in 0.22 s at speed 127
  bool ics36_position_read = true;  ///< answer `A0|id 05` (ICS 3.6); false = a pure ICS 3.5 servo
  int rcb4_sio = 1;                 ///< RCB-4: the servos sit on SIO1-4 (1) or SIO5-8 (2)
  int rcb4_cycle_ms = 10;  ///< RCB-4 output cycle: a move of `speed` frames takes speed*cycle
  std::uint32_t seed = 1;  ///< garbage bytes
  /// Every complete frame received is also handed to this (when set), e.g. to check a long
  /// run's every command without keeping them all: frames() keeps only the first kMaxKeptFrames.
  std::function<void(const Bytes&)> on_frame;
};

/// The hardware's behaviour, without I/O. Not thread-safe (SimBoard locks around it).
class SimDevice {
 public:
  explicit SimDevice(SimConfig config);

  /// Bytes due on the line at time at_s.
  struct Output {
    Bytes bytes;
    double at_s = 0;
  };
  /// Feeds bytes received at now_s; returns what the hardware sends back (ICS: the echo first).
  std::vector<Output> feed(const Bytes& in, double now_s);

  void inject(const SimFault& fault);
  void clear_faults();

  /// Simulated position (counts) of servo `id` at time now_s; throws std::out_of_range if absent.
  int position(int id, double now_s) const;
  int target(int id) const;
  bool is_free(int id) const;
  int speed(int id) const;
  /// The complete frames received, in order (checked by the safety tests): the first
  /// kMaxKeptFrames of them, so that a long run's memory stays flat; frames_received() counts all.
  const std::vector<Bytes>& frames() const { return frames_; }
  std::uint64_t frames_received() const { return frames_received_; }
  static constexpr std::size_t kMaxKeptFrames = 20000;
  const SimConfig& config() const { return config_; }

 private:
  struct Servo {
    int id = 0;
    bool free = true;
    double from = 7500, to = 7500, t0 = 0, rate = 8081;
    int stretch = 30, speed = 127, current = 0, temperature = 110;
    int current_limit = 63, temperature_limit = 80;
    std::array<std::uint8_t, 64> eeprom{};
    double at(double t) const;
  };
  Servo* find(int id);
  const Servo* find(int id) const;
  bool dead(int id) const;
  void move_to(Servo& s, int counts, double now, double duration_s);
  std::optional<Bytes> handle_ics(const Bytes& f, double now, int* replier);
  std::optional<Bytes> handle_rcb4(const Bytes& f, double now, int* addressed);
  // handle_rcb4's parts: the servo on ICS number ics_no (null: none, or dead); a position,
  // free or hold value applied over `frames` cycles; the multi-servo moves 0x10 / 0x11 and the
  // parameter write 0x12 on the payload p (true: ack; *addressed names a missing servo); the
  // memory commands 0x00 (the reply).
  Servo* rcb4_servo(int ics_no);
  void rcb4_apply(Servo& s, int value, int frames, double now);
  bool rcb4_move_several(std::uint8_t cmd, const Bytes& p, double now, int* addressed);
  bool rcb4_set_parameter(const Bytes& p);
  Bytes rcb4_memory(const Bytes& p, double now, const Bytes& ack, const Bytes& nak);
  std::optional<Bytes> read_ram(int address, int n, double now, bool* touches_dead) const;
  std::size_t ics_frame_length() const;
  std::vector<Output> apply_faults(std::optional<Bytes> reply, int servo, double now,
                                   std::uint8_t cmd);

  SimConfig config_;
  std::vector<Servo> servos_;
  std::vector<SimFault> faults_;
  std::vector<Bytes> frames_;
  std::uint64_t frames_received_ = 0;
  void keep(const Bytes& frame);
  Bytes pending_;
  double last_byte_s_ = 0;
  std::array<std::uint8_t, 0x490> ram_{};
  std::mt19937 rng_;
};

/// A SimDevice on a pseudo-terminal, served by a background thread. Open port_path() with
/// TermiosSerialPort (any baud) and talk to it with the real buses.
class SimBoard {
 public:
  /// Throws DeviceError if no pseudo-terminal can be made.
  /// `clock` (s, never going backwards) runs the simulated hardware on another time than the
  /// wall clock, e.g. a run's simulated time that goes faster than real time; empty = the
  /// steady clock from construction. It is called from the board's thread.
  explicit SimBoard(SimConfig config, std::function<double()> clock = {});
  ~SimBoard();
  SimBoard(const SimBoard&) = delete;
  SimBoard& operator=(const SimBoard&) = delete;

  /// The slave side, e.g. /dev/pts/5.
  const std::string& port_path() const { return path_; }

  void inject(const SimFault& fault);
  void clear_faults();
  int position(int id) const;
  int target(int id) const;
  bool is_free(int id) const;
  std::vector<Bytes> frames() const;
  std::uint64_t frames_received() const;

 private:
  void run();
  double now_s() const;

  mutable std::mutex mutex_;
  SimDevice device_;
  std::string path_;
  int master_ = -1;
  int slave_keepalive_ = -1;
  int wake_ = -1;  ///< eventfd that stops the thread
  std::chrono::steady_clock::time_point t0_;
  std::function<double()> clock_;
  std::atomic<bool> running_{true};
  std::thread thread_;
};

}  // namespace mealassist::servo
