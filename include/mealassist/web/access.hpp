// Who may do what on the dashboard: the address it listens on, the control token, and the
// embedded web assets (the only files it serves). Pure helpers, tested on their own.
#pragma once

#include <string>
#include <string_view>
#include <vector>

namespace mealassist::web {

/// Where the dashboard listens. Default: loopback only.
struct ListenAddress {
  std::string host = "127.0.0.1";
  int port = 8080;  ///< 0: any free port (the one taken is printed)
};

/// "ADDR:PORT", "PORT", "[v6]:PORT" or "" (the default 127.0.0.1:8080). Throws UsageError
/// naming the text when it is none of these or the port is outside 0..65535.
ListenAddress parse_listen_address(std::string_view text);

/// True for 127.0.0.0/8, ::1 and "localhost" (the default, reachable from this machine only).
bool is_loopback(std::string_view host);

/// 32 hex digits from the system's random source (std::random_device).
std::string random_token();

/// A token a caregiver may set: 8..128 characters of [A-Za-z0-9._~-] (it goes in a URL and a
/// header unchanged). Throws UsageError saying what is wrong.
void check_token(std::string_view token);

/// The request's Authorization header value is exactly "Bearer <token>". Compared in time
/// independent of where the two differ; an empty token never matches.
bool bearer_matches(std::string_view authorization, std::string_view token);

/// One embedded file of web/ (index.html, app.js, style.css).
struct Asset {
  std::string_view name;          ///< file name, e.g. "app.js"
  std::string_view content_type;  ///< "text/javascript; charset=utf-8", ...
  std::string_view body;
};

/// The asset a GET path names: "/" and "/index.html" are the page, "/assets/NAME" an
/// embedded file named exactly NAME. Anything else (other paths, "..", "%2e", a name not
/// embedded) is nullptr: nothing outside the embedded set can ever be read.
const Asset* find_asset(std::string_view path);

/// The names of every embedded asset.
std::vector<std::string_view> asset_names();

}  // namespace mealassist::web
