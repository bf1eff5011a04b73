// SimDevice: the simulated servos / RCB-4 board, byte for byte (see sim_board.hpp).
// Where KONDO's documents say nothing, the simulator's choices are stated here:
//  - an RCB-4 packet with a bad checksum, an unknown command, or one addressing a servo that
//    is absent or dead is answered with NAK (04 CMD 15 SUM);
//  - a position outside a servo's EEPROM limits (3500..11500) is clamped by the servo, as a
//    real servo does; the frame is still recorded so the tests can see what was sent;
//  - several ICS servos answering at once collide: their replies are ANDed (open drain).
#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "mealassist/servo/ics.hpp"
#include "mealassist/servo/rcb4.hpp"
#include "mealassist/servo/sim_board.hpp"

namespace mealassist::servo {
namespace {

std::uint8_t u8(int v) { return static_cast<std::uint8_t>(v & 0xFF); }

void put_nibbles(std::array<std::uint8_t, 64>& im, int first_1based, int count, int value) {
  for (int i = count - 1; i >= 0; --i) {
    im[static_cast<std::size_t>(first_1based - 1 + i)] = u8(value & 0x0F);
    value >>= 4;
  }
}

std::array<std::uint8_t, 64> default_eeprom(int id) {
  std::array<std::uint8_t, 64> im{};
  put_nibbles(im, 1, 2, 0x5A);
  put_nibbles(im, 3, 2, 60);     // stretch gain
  put_nibbles(im, 5, 2, 127);    // speed
  put_nibbles(im, 7, 2, 1);      // punch
  put_nibbles(im, 9, 2, 2);      // dead band
  put_nibbles(im, 11, 2, 40);    // damping
  put_nibbles(im, 13, 2, 250);   // safe timer
  put_nibbles(im, 15, 2, 0x0C);  // PWMINH + fixed 1
  put_nibbles(im, 17, 4, 11500);
  put_nibbles(im, 21, 4, 3500);
  put_nibbles(im, 27, 2, 10);  // 115200
  put_nibbles(im, 29, 2, 80);
  put_nibbles(im, 31, 2, 63);
  put_nibbles(im, 51, 2, 3);
  put_nibbles(im, 53, 2, 0);
  put_nibbles(im, 57, 2, id);
  put_nibbles(im, 59, 2, 120);
  put_nibbles(im, 61, 2, 60);
  put_nibbles(im, 63, 2, 254);
  return im;
}

int baud_code_rcb4(int baud) { return baud == 625000 ? 1 : baud == 1250000 ? 2 : 0; }

}  // namespace

std::string_view to_string(SimFaultKind k) {
  switch (k) {
    case SimFaultKind::kNone:
      return "none";
    case SimFaultKind::kSilence:
      return "silence";
    case SimFaultKind::kBadChecksum:
      return "checksum";
    case SimFaultKind::kGarbage:
      return "garbage";
    case SimFaultKind::kLate:
      return "late";
    case SimFaultKind::kDeadServo:
      return "dead";
  }
  return "?";
}

std::optional<SimFaultKind> parse_sim_fault(std::string_view t) {
  for (auto k : {SimFaultKind::kNone, SimFaultKind::kSilence, SimFaultKind::kBadChecksum,
                 SimFaultKind::kGarbage, SimFaultKind::kLate, SimFaultKind::kDeadServo})
    if (t == to_string(k)) return k;
  return std::nullopt;
}

double SimDevice::Servo::at(double t) const {
  if (free || to == from) return from;
  const double d = to - from;
  const double dist = rate * std::max(0.0, t - t0);
  if (dist >= std::abs(d)) return to;
  return from + (d > 0 ? dist : -dist);
}

SimDevice::SimDevice(SimConfig config) : config_(std::move(config)), rng_(config_.seed) {
  for (int id : config_.ids) {
    Servo s;
    s.id = id;
    const auto start = config_.start_positions.find(id);
    s.from = s.to = (start != config_.start_positions.end()) ? start->second : config_.start_counts;
    s.rate = config_.max_rate_counts_per_s;
    s.eeprom = default_eeprom(id);
    servos_.push_back(s);
  }
  int cycle_bits = 0;
  switch (config_.rcb4_cycle_ms) {
    case 15:
      cycle_bits = 1;
      break;
    case 20:
      cycle_bits = 2;
      break;
    case 25:
      cycle_bits = 3;
      break;
    default:
      cycle_bits = 0;
  }
  const int code = baud_code_rcb4(config_.baud);
  const int sysreg = 0x0001 | (cycle_bits << 4) | (code << 6) | (code << 13);
  ram_[0] = u8(sysreg);
  ram_[1] = u8(sysreg >> 8);
}

SimDevice::Servo* SimDevice::find(int id) {
  for (auto& s : servos_)
    if (s.id == id) return &s;
  return nullptr;
}
const SimDevice::Servo* SimDevice::find(int id) const {
  for (const auto& s : servos_)
    if (s.id == id) return &s;
  return nullptr;
}

bool SimDevice::dead(int id) const {
  return std::any_of(faults_.begin(), faults_.end(), [id](const SimFault& f) {
    return f.kind == SimFaultKind::kDeadServo && f.servo_id == id;
  });
}

void SimDevice::keep(const Bytes& frame) {
  ++frames_received_;
  if (frames_.size() < kMaxKeptFrames) frames_.push_back(frame);
  if (config_.on_frame) config_.on_frame(frame);
}

int SimDevice::position(int id, double now_s) const {
  const Servo* s = find(id);
  if (!s) throw std::out_of_range("simulated servo " + std::to_string(id) + " does not exist");
  return static_cast<int>(std::lround(s->at(now_s)));
}
int SimDevice::target(int id) const {
  const Servo* s = find(id);
  if (!s) throw std::out_of_range("simulated servo " + std::to_string(id) + " does not exist");
  return static_cast<int>(std::lround(s->to));
}
bool SimDevice::is_free(int id) const {
  const Servo* s = find(id);
  if (!s) throw std::out_of_range("simulated servo " + std::to_string(id) + " does not exist");
  return s->free;
}
int SimDevice::speed(int id) const {
  const Servo* s = find(id);
  if (!s) throw std::out_of_range("simulated servo " + std::to_string(id) + " does not exist");
  return s->speed;
}

void SimDevice::inject(const SimFault& fault) {
  if (fault.kind != SimFaultKind::kNone) faults_.push_back(fault);
}
void SimDevice::clear_faults() { faults_.clear(); }

void SimDevice::move_to(Servo& s, int counts, double now, double duration_s) {
  const double cur = s.at(now);
  const double max_rate = config_.max_rate_counts_per_s * s.speed / 127.0;
  s.from = s.free ? s.from : cur;
  s.to = std::clamp(counts, ics::kMinCounts, ics::kMaxCounts);
  s.t0 = now;
  s.free = false;
  const double d = std::abs(s.to - s.from);
  s.rate = duration_s > 0 && d > 0 ? std::min(d / duration_s, max_rate) : max_rate;
}

std::size_t SimDevice::ics_frame_length() const {
  switch (pending_[0] & 0xE0) {
    case 0x80:
      return 3;
    case 0xA0:
      return 2;
    case 0xC0:
      if (pending_.size() < 2) return 0;
      return pending_[1] == 0x00 ? 66 : 3;
    case 0xE0:
      return 4;
    default:
      return 0;
  }
}

std::vector<SimDevice::Output> SimDevice::feed(const Bytes& in, double now_s) {
  std::vector<Output> out;
  if (config_.protocol == Protocol::kIcs && !in.empty())
    out.push_back({in, now_s});                                            // adapter loop-back
  if (!pending_.empty() && now_s - last_byte_s_ > 0.05) pending_.clear();  // a stale partial frame
  if (!in.empty()) last_byte_s_ = now_s;
  pending_.insert(pending_.end(), in.begin(), in.end());
  for (;;) {
    if (config_.protocol == Protocol::kIcs) {
      while (!pending_.empty() && !(pending_[0] & 0x80)) pending_.erase(pending_.begin());
      if (pending_.empty()) break;
      const std::size_t len = ics_frame_length();
      if (len == 0 || pending_.size() < len) break;
      Bytes f(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(len));
      pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(len));
      keep(f);
      int replier = -1;
      auto reply = handle_ics(f, now_s, &replier);
      auto o = apply_faults(std::move(reply), replier, now_s, f[0]);
      out.insert(out.end(), o.begin(), o.end());
    } else {
      if (pending_.empty()) break;
      const std::size_t size = pending_[0];
      if (size < 3 || size > rcb4::kMaxPacket) {
        pending_.erase(pending_.begin());
        continue;
      }
      if (pending_.size() < size) break;
      Bytes f(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(size));
      pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(size));
      keep(f);
      int addressed = -1;
      auto reply = handle_rcb4(f, now_s, &addressed);
      auto o = apply_faults(std::move(reply), addressed, now_s, f[1]);
      out.insert(out.end(), o.begin(), o.end());
    }
  }
  return out;
}

std::vector<SimDevice::Output> SimDevice::apply_faults(std::optional<Bytes> reply, int servo,
                                                       double now, std::uint8_t) {
  if (!reply) return {};
  for (auto it = faults_.begin(); it != faults_.end(); ++it) {
    if (it->kind == SimFaultKind::kDeadServo) continue;
    if (it->servo_id >= 0 && it->servo_id != servo) continue;
    SimFault f = *it;
    if (it->count > 0 && --it->count == 0) faults_.erase(it);
    Bytes r = *reply;
    switch (f.kind) {
      case SimFaultKind::kSilence:
        return {};
      case SimFaultKind::kBadChecksum:
        if (config_.protocol == Protocol::kRcb4)
          r.back() = u8(r.back() + 1);
        else if (r.size() == 1)
          r[0] = u8(r[0] ^ 0x40);  // ID reply: breaks its 111 header
        else
          r.back() |= 0x80;
        return {{r, now}};
      case SimFaultKind::kGarbage: {
        Bytes g(std::max<std::size_t>(r.size(), 3));
        for (auto& b : g) b = u8(static_cast<int>(rng_() & 0xFF));
        // Never a valid reply: ICS replies start 000/001/010/111, an RCB-4 SIZE is <= 128.
        g[0] = u8((config_.protocol == Protocol::kIcs ? 0x70 : 0xF0) | (g[0] & 0x0F));
        return {{g, now}};
      }
      case SimFaultKind::kLate:
        return {{r, now + std::chrono::duration<double>(f.delay).count()}};
      default:
        return {{r, now}};
    }
  }
  return {{*reply, now}};
}

std::optional<Bytes> SimDevice::handle_ics(const Bytes& f, double now, int* replier) {
  const std::uint8_t c = f[0] & 0xE0;
  const int id = f[0] & 0x1F;
  for (std::size_t i = 1; i < f.size(); ++i)
    if (f[i] & 0x80) return std::nullopt;  // not a valid frame: servos ignore it
  std::vector<Bytes> replies;
  auto each = [&](auto&& fn) {
    for (auto& s : servos_)
      if (s.id == id && !dead(s.id)) fn(s);
  };
  if (c == 0x80) {
    const int value = (f[1] << 7) | f[2];
    each([&](Servo& s) {
      const int cur = static_cast<int>(std::lround(s.at(now)));
      replies.push_back(
          {ics::position_reply_command(id, config_.baud), u8((cur >> 7) & 0x7F), u8(cur & 0x7F)});
      if (value == ics::kFreeCounts) {
        s.from = s.to = s.at(now);
        s.free = true;
      } else {
        move_to(s, value, now, 0);
      }
    });
  } else if (c == 0xA0) {
    const int sub = f[1];
    each([&](Servo& s) {
      const auto h = u8(0x20 | id);
      switch (sub) {
        case 1:
          replies.push_back({h, 1, u8(s.stretch)});
          break;
        case 2:
          replies.push_back({h, 2, u8(s.speed)});
          break;
        case 3:
          replies.push_back({h, 3, u8(s.current)});
          break;
        case 4:
          replies.push_back({h, 4, u8(s.temperature)});
          break;
        case 5:
          if (config_.ics36_position_read) {
            const int cur = static_cast<int>(std::lround(s.at(now)));
            replies.push_back({h, 5, u8((cur >> 7) & 0x7F), u8(cur & 0x7F)});
          }
          break;
        case 0: {
          Bytes r{h, 0};
          r.insert(r.end(), s.eeprom.begin(), s.eeprom.end());
          replies.push_back(r);
          break;
        }
        default:
          break;
      }
    });
  } else if (c == 0xC0) {
    const int sub = f[1];
    each([&](Servo& s) {
      const auto h = u8(0x40 | id);
      if (f.size() == 66 && sub == 0) {
        std::copy(f.begin() + 2, f.end(), s.eeprom.begin());
        replies.push_back({h, 0});
        return;
      }
      const int v = f[2];
      const int hi = sub == 3 ? 63 : 127;
      if (v < 1 || v > hi || sub < 1 || sub > 4) return;
      if (sub == 1) s.stretch = v;
      if (sub == 2) s.speed = v;
      if (sub == 3) s.current_limit = v;
      if (sub == 4) s.temperature_limit = v;
      replies.push_back({h, u8(sub), u8(v)});
    });
  } else if (c == 0xE0) {
    const bool read = f == Bytes{0xFF, 0x00, 0x00, 0x00};
    const bool write = f[1] == 1 && f[2] == 1 && f[3] == 1;
    for (auto& s : servos_) {
      if (dead(s.id)) continue;
      if (read)
        replies.push_back({u8(0xE0 | s.id)});
      else if (write) {
        s.id = id;
        put_nibbles(s.eeprom, 57, 2, id);
        replies.push_back({u8(0xE0 | id)});
      }
    }
  }
  if (replies.empty()) return std::nullopt;
  Bytes r = replies[0];
  for (const auto& o : replies)  // collisions on the open-drain line
    for (std::size_t i = 0; i < r.size() && i < o.size(); ++i) r[i] &= o[i];
  *replier = c == 0xE0 ? -1 : id;
  return r;
}

std::optional<Bytes> SimDevice::read_ram(int address, int n, double now,
                                         bool* touches_missing) const {
  Bytes data;
  const int block_end = rcb4::kServoBlockBase + rcb4::kServoBlockSize * (rcb4::kMaxIcsNo + 1);
  for (int a = address; a < address + n; ++a) {
    if (a < 0 || a >= static_cast<int>(ram_.size())) return std::nullopt;
    if (a >= rcb4::kServoBlockBase && a < block_end) {
      const int ics_no = (a - rcb4::kServoBlockBase) / rcb4::kServoBlockSize;
      const int off = (a - rcb4::kServoBlockBase) % rcb4::kServoBlockSize;
      const Servo* s = ics_no % 2 == config_.rcb4_sio - 1 ? find(ics_no / 2) : nullptr;
      if (!s || dead(s->id)) {
        *touches_missing = true;
        data.push_back(0);
        continue;
      }
      const int cur = static_cast<int>(std::lround(s->at(now)));
      const int out = s->free ? rcb4::kFreeValue : static_cast<int>(std::lround(s->to));
      std::uint8_t b = 0;
      switch (off) {
        case 1:
          b = u8(s->id);
          break;
        case 4:
          b = u8(cur);
          break;
        case 5:
          b = u8(cur >> 8);
          break;
        case 6:
          b = u8(out);
          break;
        case 7:
          b = u8(out >> 8);
          break;
        default:
          b = 0;
      }
      data.push_back(b);
    } else {
      data.push_back(ram_[static_cast<std::size_t>(a)]);
    }
  }
  return data;
}

namespace {
// The ICS numbers of the 40-bit servo mask at p[at ..].
std::vector<int> mask_nos(const Bytes& p, std::size_t at) {
  std::vector<int> nos;
  for (int n = 0; n < 40; ++n)
    if (p[at + static_cast<std::size_t>(n / 8)] & (1u << (n % 8))) nos.push_back(n);
  return nos;
}
}  // namespace

SimDevice::Servo* SimDevice::rcb4_servo(int ics_no) {
  if (ics_no % 2 != config_.rcb4_sio - 1) return nullptr;
  Servo* s = find(ics_no / 2);
  return s && !dead(s->id) ? s : nullptr;
}

void SimDevice::rcb4_apply(Servo& s, int value, int frames, double now) {
  if (value == rcb4::kFreeValue) {
    s.from = s.to = s.at(now);
    s.free = true;
  } else if (value == rcb4::kHoldValue) {
    move_to(s, static_cast<int>(std::lround(s.at(now))), now, 0);
  } else {
    move_to(s, value, now, frames * config_.rcb4_cycle_ms / 1000.0);
  }
}

bool SimDevice::rcb4_move_several(std::uint8_t cmd, const Bytes& p, double now, int* addressed) {
  if (p.size() < 5) return false;
  const auto nos = mask_nos(p, 0);
  const std::size_t per = cmd == 0x10 ? 2 : 3;
  const std::size_t head = cmd == 0x10 ? 6 : 5;
  if (nos.empty() || p.size() != head + per * nos.size() || (cmd == 0x10 && p[5] == 0))
    return false;
  std::vector<Servo*> ss;
  for (int n : nos) {
    Servo* s = rcb4_servo(n);
    if (!s) {
      *addressed = n / 2;
      return false;
    }
    ss.push_back(s);
  }
  for (std::size_t i = 0; i < nos.size(); ++i) {
    const std::size_t at = head + per * i;
    const int frames = cmd == 0x10 ? p[5] : p[at];
    const std::size_t lo = cmd == 0x10 ? at : at + 1;
    if (frames == 0) return false;
    rcb4_apply(*ss[i], p[lo] | (p[lo + 1] << 8), frames, now);
  }
  return true;
}

bool SimDevice::rcb4_set_parameter(const Bytes& p) {
  if (p.size() < 6) return false;
  const auto nos = mask_nos(p, 0);
  const int sub = p[5];
  if (nos.empty() || p.size() != 6 + nos.size() || (sub != 1 && sub != 2)) return false;
  for (std::size_t i = 0; i < nos.size(); ++i) {
    Servo* s = rcb4_servo(nos[i]);
    const int v = p[6 + i];
    if (!s || v < 1 || v > 127) return false;
    (sub == 1 ? s->stretch : s->speed) = v;
  }
  return true;
}

Bytes SimDevice::rcb4_memory(const Bytes& p, double now, const Bytes& ack, const Bytes& nak) {
  if (p.empty()) return nak;
  bool missing = false;
  if (p[0] == rcb4::kRamToCom && p.size() == 7 && p[1] == 0 && p[2] == 0 && p[3] == 0) {
    auto d = read_ram(p[4] | (p[5] << 8), p[6], now, &missing);
    if (!d || missing || p[6] == 0) return nak;
    return rcb4::make_packet(0x00, *d);
  }
  if (p[0] == rcb4::kDeviceToCom && p.size() == 7 && p[4] < rcb4::kServoBlockSize &&
      p[5] <= rcb4::kMaxIcsNo && p[6] >= 1 && p[4] + p[6] <= rcb4::kServoBlockSize) {
    auto d = read_ram(rcb4::servo_ram_address(p[5], p[4]), p[6], now, &missing);
    if (!d || missing) return nak;
    return rcb4::make_packet(0x00, *d);
  }
  if (p[0] == rcb4::kComToRam && p.size() >= 5 && p[3] == 0) {
    const std::size_t a = p[1] | (p[2] << 8);
    if (a + (p.size() - 4) > ram_.size()) return nak;
    std::copy(p.begin() + 4, p.end(), ram_.begin() + static_cast<std::ptrdiff_t>(a));
    return ack;
  }
  return nak;
}

std::optional<Bytes> SimDevice::handle_rcb4(const Bytes& f, double now, int* addressed) {
  const std::uint8_t cmd = f[1];
  const Bytes nak = rcb4::make_packet(cmd, {rcb4::kNak});
  const Bytes ack = rcb4::make_packet(cmd, {rcb4::kAck});
  if (rcb4::checksum(f.data(), f.size() - 1) != f.back()) return nak;
  const Bytes p(f.begin() + 2, f.end() - 1);
  switch (cmd) {
    case 0xFE:
      return p.empty() || p == Bytes{rcb4::kAck}
                 ? std::optional<Bytes>(rcb4::make_packet(0xFE, {rcb4::kAck}))
                 : nak;
    case 0xFD: {
      if (!p.empty()) return nak;
      std::string v = "RCB-4HV mealassist sim V1.0";
      v.resize(32, ' ');
      return rcb4::make_packet(0xFD, Bytes(v.begin(), v.end()));
    }
    case 0x0F: {
      if (p.size() != 4 || p[1] == 0) return nak;
      Servo* s = rcb4_servo(p[0] & 0x7F);
      *addressed = (p[0] & 0x7F) / 2;
      if (!s) return nak;
      rcb4_apply(*s, p[2] | (p[3] << 8), p[1], now);
      return ack;
    }
    case 0x10:
    case 0x11:
      return rcb4_move_several(cmd, p, now, addressed) ? ack : nak;
    case 0x12:
      return rcb4_set_parameter(p) ? ack : nak;
    case 0x00:
      return rcb4_memory(p, now, ack, nak);
    case 0x0B:
    case 0x0C:
      return p.size() == 4 ? ack : nak;  // no motion programs in the simulator
    default:
      return nak;
  }
}

}  // namespace mealassist::servo
