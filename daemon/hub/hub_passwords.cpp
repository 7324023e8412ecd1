// Clinic users' password hashes (hub_passwords.h). yescrypt with libxcrypt's default cost;
// crypt_rn reports failure with NULL (never the "*0" strings of crypt()).
#include "hub_passwords.h"

#include <crypt.h>
#include <sys/random.h>

#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>

namespace armcap::daemon {

bool isClinicUserName(const std::string& name) {
  if (name.empty() || name.size() > 64) return false;
  for (unsigned char c : name)
    if (!std::isalnum(c) && c != '.' && c != '-' && c != '_' && c != '@') return false;
  return true;
}

std::string hashPassword(const std::string& password) {
  char setting[CRYPT_GENSALT_OUTPUT_SIZE];
  if (!crypt_gensalt_rn("$y$", 0, nullptr, 0, setting, sizeof setting))
    throw std::runtime_error(std::string("cannot make a yescrypt salt: ") + std::strerror(errno));
  auto data = std::make_unique<crypt_data>();
  const char* hash = crypt_rn(password.c_str(), setting, data.get(), sizeof *data);
  if (!hash) throw std::runtime_error(std::string("cannot hash the password: ") + std::strerror(errno));
  return hash;
}

bool passwordMatches(const std::string& password, const std::string& hash) {
  // crypt_rn reads a C string: a password with a NUL in it would be cut short there.
  if (hash.empty() || hash[0] != '$' || password.find('\0') != std::string::npos) return false;
  auto data = std::make_unique<crypt_data>();
  const char* again = crypt_rn(password.c_str(), hash.c_str(), data.get(), sizeof *data);
  if (!again || std::strlen(again) != hash.size()) return false;
  unsigned char difference = 0;
  for (size_t i = 0; i < hash.size(); ++i)
    difference |= static_cast<unsigned char>(again[i] ^ hash[i]);
  return difference == 0;
}

std::string newLoginToken() {
  unsigned char bytes[32];
  size_t got = 0;
  while (got < sizeof bytes) {
    const ssize_t n = getrandom(bytes + got, sizeof bytes - got, 0);
    if (n < 0 && errno != EINTR)
      throw std::runtime_error(std::string("getrandom: ") + std::strerror(errno));
    if (n > 0) got += static_cast<size_t>(n);
  }
  std::string out;
  char hex[3];
  for (unsigned char b : bytes) {
    std::snprintf(hex, sizeof hex, "%02x", b);
    out += hex;
  }
  return out;
}

}  // namespace armcap::daemon
