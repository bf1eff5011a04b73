// ServoBus: what the arm controller uses to drive the KONDO servos, and its two real
// implementations over a SerialPort: IcsBus (servos directly through a USB-ICS adapter,
// half-duplex echo) and Rcb4Bus (the RCB-4HV board). Calls never throw for a servo fault:
// they return a BusResult saying what happened; the port failing throws DeviceError.
// Safety: every target is checked against the configured safe range before any byte goes
// out; a value outside it is refused (Fault::kOutOfSafeRange), never clamped.
#pragma once

#include <array>
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <vector>

#include "mealassist/common/count_range.hpp"
#include "mealassist/servo/protocol.hpp"
#include "mealassist/servo/serial_port.hpp"

namespace mealassist::servo {

/// Positions (servo counts) a servo may be sent: the arm's own range type (common/count_range.hpp).
using SafeRange = CountRange;

/// The three arm joints' servo IDs by default: 1 (shoulder), 2 (elbow), 3 (wrist). ID 0 is
/// the factory ID; give each servo its own ID (one at a time on the bus) before chaining them.
inline const std::vector<int> kDefaultJointIds = {1, 2, 3};
inline constexpr int kHomeCounts = 7500;

/// Settings of a bus. validate() throws ConfigError on a bad value.
struct BusConfig {
  Protocol protocol = Protocol::kIcs;
  int baud = 115200;  ///< one of supported_bauds(protocol): 115200, 625000 or 1250000
  SafeRange safe{};
  std::chrono::microseconds reply_timeout{100000};  ///< per attempt, for the whole reply
  int retries = 2;                                  ///< extra attempts after the first (0..10)
  std::vector<int> ids = kDefaultJointIds;          ///< servos this bus drives
  int rcb4_sio = 1;                                 ///< RCB-4: servos on SIO1-4 (1) or SIO5-8 (2)
  int rcb4_speed_frames = 2;  ///< RCB-4: interpolation frames per move (1..255)
  void validate() const;
};

/// The baud rates `protocol`'s link offers: ics::kBaudRates for servos on a USB-ICS adapter,
/// rcb4::kBaudRates for the RCB-4HV's COM port.
std::span<const int> supported_bauds(Protocol protocol);
bool is_supported_baud(Protocol protocol, int baud);
/// "115200, 625000 or 1250000": the rates of supported_bauds(protocol) for a message.
std::string supported_bauds_text(Protocol protocol);
/// The highest servo ID `protocol` addresses: 31 (ICS 3.5), 17 (RCB-4, per SIO line).
int max_servo_id(Protocol protocol);

/// What a bus call did. ok() when fault == kNone.
struct [[nodiscard]] BusResult {
  Fault fault = Fault::kNone;
  int attempts = 0;                    ///< frames sent (0 when refused before sending)
  std::vector<Fault> attempt_faults;   ///< one per attempt; the last one is the outcome
  std::optional<int> position_counts;  ///< the servo's reported current position, if any
  std::optional<int> value;  ///< another value the reply carried (ICS ping: stretch; ID; parameter)
  std::string detail;        ///< a sentence naming the servo and port when not ok
  bool ok() const { return fault == Fault::kNone; }
};

/// One servo target for move_many().
struct ServoTarget {
  int id = 0;
  int counts = 0;
};

/// The operation a logged frame belongs to.
enum class BusOp : std::uint8_t { kPing, kMove, kFree, kHold, kRead, kSetSpeed, kReadId, kWriteId };
std::string_view to_string(BusOp op);

/// One entry of the command log: a frame that was sent (with its reply), or a command that
/// was refused before sending (attempt 0, empty tx).
struct CommandRecord {
  std::chrono::steady_clock::time_point time;
  std::string port;
  Protocol protocol = Protocol::kIcs;
  BusOp op = BusOp::kPing;
  std::vector<ServoTarget> targets;  ///< ids (and counts for moves) this frame addresses
  int attempt = 0;                   ///< 1-based; 0 = refused before sending
  Bytes tx;                          ///< what went out (without echo)
  Bytes rx;                          ///< everything that came back (ICS: echo + reply)
  Fault fault = Fault::kNone;
  std::string detail;
  std::chrono::microseconds round_trip{0};  ///< from write() to the end of the reply (or timeout)
};
using CommandLogger = std::function<void(const CommandRecord&)>;
/// One line for a log: "ics /dev/pts/3 move 1=9000 #1 tx [81 46 28] rx [...] ok".
std::string describe(const CommandRecord& record);

/// The servo bus the controller drives. IDs are servo IDs (0..31 ICS, 0..17 on an RCB-4 SIO
/// line). Not thread-safe: one caller at a time.
class ServoBus {
 public:
  virtual ~ServoBus() = default;
  /// Is the servo (ICS) or board (RCB-4) there and answering? Harmless: reads a parameter.
  virtual BusResult ping(int id) = 0;
  /// Command one servo to `counts` (inside the safe range, else refused before sending).
  virtual BusResult move(int id, int counts) = 0;
  /// Command several servos; all targets are checked before anything is sent. ICS: one frame
  /// per servo, one result each; RCB-4: one packet, the same result for each target.
  virtual std::vector<BusResult> move_many(std::span<const ServoTarget> targets) = 0;
  /// Torque off. ICS reports the position.
  virtual BusResult free(int id) = 0;
  /// Hold where it is now (ICS: capture the current position and command it; refused when
  /// that lies outside the safe range. RCB-4: the board's hold value 0x7FFF).
  virtual BusResult hold(int id) = 0;
  /// Current position in counts, without changing what the servo does.
  virtual BusResult read_position(int id) = 0;
  /// Servo speed parameter 1..127 (127 fastest). Written to the servo's EEPROM too: not per frame.
  virtual BusResult set_speed(int id, int speed) = 0;
  /// The frames move/free/ping would send, without sending (for --dry-run). Throws
  /// std::invalid_argument with the refusal reason for an unsafe target.
  virtual std::vector<Bytes> plan(BusOp op, std::span<const ServoTarget> targets) const = 0;

  const BusConfig& config() const { return config_; }
  /// Every frame sent (and every refusal) is passed to this logger.
  void set_logger(CommandLogger logger) { logger_ = std::move(logger); }

 protected:
  /// Validates `config` as a bus of `protocol` (the protocol of the subclass, whatever
  /// config.protocol said).
  ServoBus(BusConfig config, Protocol protocol);
  BusConfig config_;
  CommandLogger logger_;
};

/// Validity of a single move target; kNone when it may be sent.
Fault check_target(const BusConfig& config, int id, int counts, std::string* why);

/// ICS 3.5 servos directly on the line (USB-ICS adapter). Reads and verifies the adapter's
/// echo of every frame before the servo's reply; accepts the ID-0-at-115200 quirk.
class IcsBus final : public ServoBus {
 public:
  IcsBus(SerialPort& port, BusConfig config);
  BusResult ping(int id) override;
  BusResult move(int id, int counts) override;
  std::vector<BusResult> move_many(std::span<const ServoTarget> targets) override;
  BusResult free(int id) override;
  /// Hold where it is: the position from read_position(), then a move there. An ICS 3.5 servo
  /// that cannot be read without a command is captured with `free` first (torque is off for the
  /// one frame in between), so an old target is never re-sent.
  BusResult hold(int id) override;
  /// Read-only: the ICS 3.6 read `A0|id 05`. An ICS 3.5 servo stays silent (remembered per ID,
  /// not probed again); then, if this bus last sent it `free`, free is re-sent (its reply is the
  /// position and it changes nothing on a free servo); else kUnsupported and nothing that could
  /// move the servo was sent. Never re-sends a move: after a power cycle or another process's
  /// `free`, that would re-energise the servo and drive it to an old target.
  BusResult read_position(int id) override;
  /// read_position(), and where that is kUnsupported (ICS 3.5 servo, last command a move),
  /// RE-SENDS THE LAST MOVE this bus gave the servo and returns the position in its reply.
  /// That re-energises the servo and drives it to that target if it was freed or power-cycled
  /// meanwhile: only for polling a move this process has just sent (the CLI's `move --wait`).
  BusResult read_position_resending_move(int id);
  BusResult set_speed(int id, int speed) override;
  std::vector<Bytes> plan(BusOp op, std::span<const ServoTarget> targets) const override;
  /// ID command: only one servo may be on the bus. The ID comes back in `value`.
  BusResult read_id();
  BusResult write_id(int new_id);
  /// Reads stretch, speed, current (0..63 one way, 64..127 the other, 0.1 A per count) or
  /// temperature (smaller = hotter) into `value`. (kPosition: use read_position.)
  BusResult read_parameter(int id, std::uint8_t sub);
  /// The servo's 64-byte EEPROM image, parsed; a bad reply or image gives the fault.
  Decoded<std::array<std::uint8_t, 64>> read_eeprom(int id);

 private:
  enum class Carries : std::uint8_t { kNothing, kPosition, kValue };
  /// Sends tx, reads echo + reply_len bytes, verifies the echo and decodes the reply with
  /// `decode`, retrying up to config.retries times.
  BusResult transact(BusOp op, std::vector<ServoTarget> targets, const Bytes& tx,
                     std::size_t reply_len, const std::function<Decoded<int>(const Bytes&)>& decode,
                     Carries carries);
  SerialPort& port_;
  std::map<int, int> last_command_;  ///< id -> last position value sent (0 = free)
  std::set<int> no_position_read_;   ///< ids that did not answer the ICS 3.6 position read
};

/// The RCB-4HV board's COM port. Moves use 0x0F (one servo) or 0x10 (several, one packet),
/// free/hold the board values 0x8000/0x7FFF, positions are read from the servo's RAM block.
class Rcb4Bus final : public ServoBus {
 public:
  Rcb4Bus(SerialPort& port, BusConfig config);
  /// ACK check `04 FE 06 08`, then a read of the servo's measured position.
  BusResult ping(int id) override;
  BusResult move(int id, int counts) override;
  std::vector<BusResult> move_many(std::span<const ServoTarget> targets) override;
  BusResult free(int id) override;
  BusResult hold(int id) override;
  BusResult read_position(int id) override;
  BusResult set_speed(int id, int speed) override;
  std::vector<Bytes> plan(BusOp op, std::span<const ServoTarget> targets) const override;
  /// The board's version string (command FD).
  Decoded<std::string> version();

 private:
  enum class Carries : std::uint8_t { kNothing, kPosition, kValue };
  BusResult transact(BusOp op, std::vector<ServoTarget> targets, const Bytes& tx,
                     const std::function<Decoded<int>(const Bytes&)>& decode, Carries carries);
  int ics_no(int id) const;
  SerialPort& port_;
};

/// Makes the bus for config.protocol over `port` (validates the config).
std::unique_ptr<ServoBus> make_bus(SerialPort& port, const BusConfig& config);

/// Throws DeviceError with the result's detail when it is not ok (for the CLI and setup code).
const BusResult& require(const BusResult& result);

}  // namespace mealassist::servo
