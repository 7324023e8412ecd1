// What armcap-hub's HTTP servers share (hub_http.h).
#include "hub_http.h"

#include <arpa/inet.h>

#include <cctype>
#include <stdexcept>

namespace armcap::daemon {

sockaddr_in parseListenAddress(const std::string& listen, const std::string& key) {
  const size_t colon = listen.rfind(':');
  sockaddr_in address{};
  address.sin_family = AF_INET;
  const std::string host = colon == std::string::npos ? "" : listen.substr(0, colon);
  const std::string portText = colon == std::string::npos ? "" : listen.substr(colon + 1);
  if (inet_pton(AF_INET, host.c_str(), &address.sin_addr) != 1 || portText.empty() ||
      portText.size() > 5 || portText.find_first_not_of("0123456789") != std::string::npos ||
      std::stoi(portText) > 65535)
    throw std::runtime_error("[hub] " + key + ": expected \"IPV4:PORT\", got \"" + listen + "\"");
  address.sin_port = htons(static_cast<uint16_t>(std::stoi(portText)));
  return address;
}

bool isSessionUid(const std::string& text) {
  if (text.size() != 36) return false;
  for (std::size_t i = 0; i < text.size(); ++i) {
    const bool dash = i == 8 || i == 13 || i == 18 || i == 23;
    if (dash != (text[i] == '-')) return false;
    if (!dash && !std::isxdigit(static_cast<unsigned char>(text[i]))) return false;
  }
  return true;
}

}  // namespace armcap::daemon
