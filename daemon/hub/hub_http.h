// Internal to armcap-hub: what its two HTTP servers (metrics, dashboard) share.
#pragma once

#include <netinet/in.h>

#include <string>

namespace armcap::daemon {

/// "IPV4:PORT" (port 0: any free one) as a socket address; throws std::runtime_error naming
/// the [hub] key when it is not one.
sockaddr_in parseListenAddress(const std::string& listen, const std::string& key);

/// A session uid as the kiosks give it: 8-4-4-4-12 hexadecimal digits.
bool isSessionUid(const std::string& text);

}  // namespace armcap::daemon
