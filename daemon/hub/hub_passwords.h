// Internal to armcap-hub: the clinic users' passwords, hashed with crypt(3) yescrypt
// (libxcrypt, as Debian hashes /etc/shadow), and the random tokens of their logins.
#pragma once

#include <string>

namespace armcap::daemon {

/// A clinic user's name: 1-64 letters, digits, '.', '-', '_' or '@'.
bool isClinicUserName(const std::string& name);

/// A new "$y$..." hash of the password with a fresh random salt; throws std::runtime_error
/// when libcrypt cannot make one.
std::string hashPassword(const std::string& password);

/// The password hashes to `hash` (compared in constant time); false for any malformed hash
/// and for a password with a NUL character.
bool passwordMatches(const std::string& password, const std::string& hash);

/// 32 random bytes (getrandom) as 64 hex digits: a login cookie's value.
std::string newLoginToken();

}  // namespace armcap::daemon
