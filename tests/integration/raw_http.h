#pragma once
// Raw TCP for the tests that speak HTTP the way a hostile client does: connections held open,
// heads sent in pieces, answers read by hand.
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <string>

namespace semmap::test {

using Clock = std::chrono::steady_clock;

inline double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

/// A connection to 127.0.0.1:port with a 5 s receive timeout, or -1.
inline int connectTo(int port) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<std::uint16_t>(port));
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return -1;
  }
  timeval tv{5, 0};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  return fd;
}

inline bool sendAll(int fd, const std::string& bytes) {
  return ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(bytes.size());
}

/// Reads until the end of an answer's head (or the receive timeout, or the peer closes).
inline std::string readHead(int fd) {
  std::string out;
  char buf[4096];
  for (ssize_t n;
       out.find("\r\n\r\n") == std::string::npos && (n = ::recv(fd, buf, sizeof buf, 0)) > 0;) {
    out.append(buf, static_cast<std::size_t>(n));
  }
  return out;
}

/// Sends raw bytes on a new connection and returns the head of what came back.
inline std::string rawExchange(int port, const std::string& request) {
  const int fd = connectTo(port);
  if (fd < 0) return "";
  (void)sendAll(fd, request);
  std::string out = readHead(fd);
  ::close(fd);
  return out;
}

}  // namespace semmap::test
