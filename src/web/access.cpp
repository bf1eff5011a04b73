#include "mealassist/web/access.hpp"

#include <charconv>
#include <random>

#include "mealassist/common/error.hpp"

namespace mealassist::web {

namespace detail {
struct EmbeddedAsset {
  const char* name;
  const char* content_type;
  const char* body;
  unsigned long size;
};
extern const EmbeddedAsset kWebAssets[];
extern const unsigned long kWebAssetCount;
}  // namespace detail

namespace {

int parse_port(std::string_view text, std::string_view whole) {
  int port = -1;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), port);
  if (text.empty() || ec != std::errc() || end != text.data() + text.size() || port < 0 ||
      port > 65535)
    throw UsageError("--ui: '" + std::string(whole) + "' is not ADDR:PORT with a port 0..65535");
  return port;
}

bool token_char(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' ||
         c == '_' || c == '~' || c == '-';
}

const std::vector<Asset>& assets() {
  static const std::vector<Asset> all = [] {
    std::vector<Asset> v;
    for (unsigned long i = 0; i < detail::kWebAssetCount; ++i) {
      const detail::EmbeddedAsset& a = detail::kWebAssets[i];
      if (a.name) v.push_back({a.name, a.content_type, std::string_view(a.body, a.size)});
    }
    return v;
  }();
  return all;
}

}  // namespace

ListenAddress parse_listen_address(std::string_view text) {
  ListenAddress a;
  if (text.empty()) return a;
  if (text.find_first_not_of("0123456789") == std::string_view::npos) {
    a.port = parse_port(text, text);
    return a;
  }
  std::size_t colon;
  if (text.front() == '[') {  // [v6]:PORT
    const std::size_t close = text.find(']');
    if (close == std::string_view::npos || close + 1 >= text.size() || text[close + 1] != ':')
      throw UsageError("--ui: '" + std::string(text) + "' is not [ADDR]:PORT");
    a.host = std::string(text.substr(1, close - 1));
    colon = close + 1;
  } else {
    colon = text.rfind(':');
    if (colon == std::string_view::npos || text.find(':') != colon)
      throw UsageError("--ui: '" + std::string(text) +
                       "' is not ADDR:PORT (an IPv6 address goes in [ ])");
    a.host = std::string(text.substr(0, colon));
  }
  if (a.host.empty()) a.host = "127.0.0.1";
  for (char c : a.host)
    if (!(token_char(c) || c == ':'))
      throw UsageError("--ui: '" + std::string(text) +
                       "' has an address with a character that is not allowed");
  a.port = parse_port(text.substr(colon + 1), text);
  return a;
}

bool is_loopback(std::string_view host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

std::string random_token() {
  std::random_device rd;
  static const char* kHex = "0123456789abcdef";
  std::string t;
  for (int i = 0; i < 4; ++i) {
    std::uint64_t v = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
    for (int k = 0; k < 8; ++k, v >>= 4) t.push_back(kHex[v & 15]);
  }
  return t;
}

void check_token(std::string_view token) {
  if (token.size() < 8 || token.size() > 128)
    throw UsageError("--ui-token: the token must have 8 to 128 characters (it has " +
                     std::to_string(token.size()) + ")");
  for (char c : token)
    if (!token_char(c))
      throw UsageError("--ui-token: the token may contain only letters, digits and . _ ~ -");
}

bool bearer_matches(std::string_view authorization, std::string_view token) {
  constexpr std::string_view kScheme = "Bearer ";
  if (token.empty() || authorization.size() != kScheme.size() + token.size()) return false;
  unsigned diff = 0;
  for (std::size_t i = 0; i < kScheme.size(); ++i)
    diff |= static_cast<unsigned char>(authorization[i] ^ kScheme[i]);
  for (std::size_t i = 0; i < token.size(); ++i)
    diff |= static_cast<unsigned char>(authorization[kScheme.size() + i] ^ token[i]);
  return diff == 0;
}

const Asset* find_asset(std::string_view path) {
  std::string_view name;
  constexpr std::string_view kPrefix = "/assets/";
  if (path == "/" || path == "/index.html")
    name = "index.html";
  else if (path.size() > kPrefix.size() && path.substr(0, kPrefix.size()) == kPrefix)
    name = path.substr(kPrefix.size());
  else
    return nullptr;
  for (const Asset& a : assets())
    if (a.name == name) return &a;  // exact names only: "..", "/" or "%" never match one
  return nullptr;
}

std::vector<std::string_view> asset_names() {
  std::vector<std::string_view> v;
  for (const Asset& a : assets()) v.push_back(a.name);
  return v;
}

}  // namespace mealassist::web
