#include "server/drive/transport.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "server/realtime/clock.hpp"

namespace otolith::server::drive {
namespace {

std::string errno_text(const char* what) {
  return std::string(what) + ": " + std::strerror(errno);
}

speed_t standard_speed(int baud) {
  switch (baud) {
    case 50:
      return B50;
    case 75:
      return B75;
    case 110:
      return B110;
    case 134:
      return B134;
    case 150:
      return B150;
    case 200:
      return B200;
    case 300:
      return B300;
    case 600:
      return B600;
    case 1200:
      return B1200;
    case 1800:
      return B1800;
    case 2400:
      return B2400;
    case 4800:
      return B4800;
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 500000:
      return B500000;
    case 576000:
      return B576000;
    case 921600:
      return B921600;
    case 1000000:
      return B1000000;
    case 1152000:
      return B1152000;
    case 1500000:
      return B1500000;
    case 2000000:
      return B2000000;
    case 2500000:
      return B2500000;
    case 3000000:
      return B3000000;
    case 3500000:
      return B3500000;
    case 4000000:
      return B4000000;
    default:
      return B0;
  }
}

/// Waits for `events` on `fd` until `deadline_ns`: 1 ready, 0 timeout, −1 hang-up or error.
int wait_fd(int fd, short events, std::int64_t deadline_ns) {
  for (;;) {
    const std::int64_t left_ns = deadline_ns - monotonic_ns();
    if (left_ns <= 0) return 0;
    pollfd p{fd, events, 0};
    const int r = ::poll(&p, 1, static_cast<int>((left_ns + 999'999) / 1'000'000));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return -1;
    if (r == 0) continue;
    if (p.revents & events) return 1;
    if (p.revents & (POLLHUP | POLLERR | POLLNVAL)) return -1;
  }
}

/// One file descriptor that writes and reads; the serial port and the UDP socket differ in how
/// they are opened.
class FdTransport : public Transport {
 public:
  explicit FdTransport(std::string name) : name_(std::move(name)) {}
  ~FdTransport() override { close(); }
  const std::string& name() const override { return name_; }
  void close() override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  bool is_open() const override { return fd_ >= 0; }

  WriteResult write_all(const std::uint8_t* data, std::size_t size, int timeout_ms, std::string& error) override {
    if (fd_ < 0) {
      error = "not open";
      return WriteResult::kError;
    }
    const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
    std::size_t done = 0;
    while (done < size) {
      const ssize_t n = ::write(fd_, data + done, size - done);
      if (n > 0) {
        done += static_cast<std::size_t>(n);
        continue;
      }
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        const int w = wait_fd(fd_, POLLOUT, deadline);
        if (w == 0) {
          error = "write timed out after " + std::to_string(timeout_ms) + " ms (" + std::to_string(done) + " of " +
                  std::to_string(size) + " bytes)";
          return WriteResult::kTimeout;
        }
        if (w < 0) {
          error = "hang-up while writing";
          return WriteResult::kError;
        }
        continue;
      }
      error = n == 0 ? std::string("write wrote nothing") : errno_text("write");
      return WriteResult::kError;
    }
    return WriteResult::kOk;
  }

  std::size_t read_line(char* out, std::size_t capacity, int timeout_ms) override {
    if (fd_ < 0 || capacity < 2) return 0;
    const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
    std::size_t n = 0;
    while (n + 1 < capacity) {
      if (wait_fd(fd_, POLLIN, deadline) != 1) return 0;
      char ch = 0;
      const ssize_t r = ::read(fd_, &ch, 1);
      if (r < 0 && (errno == EINTR || errno == EAGAIN)) continue;
      if (r <= 0) return 0;
      out[n++] = ch;
      if (ch == '\n') break;
    }
    out[n] = '\0';
    return n;
  }

  void discard_input() override {
    if (fd_ < 0) return;
    char buffer[256];
    while (::read(fd_, buffer, sizeof buffer) > 0) {
    }
  }

 protected:
  std::string name_;
  int fd_ = -1;
};

class SerialPort : public FdTransport {
 public:
  SerialPort(const std::string& device, int baud) : FdTransport(device), device_(device), baud_(baud) {}

  bool open(std::string& error) override {
    close();
    // Non-blocking so that neither open (a modem line waiting for carrier) nor a write can hang
    // the writer thread; writes wait in poll() with a deadline instead.
    const int fd = ::open(device_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
      error = errno_text(("open " + device_).c_str());
      return false;
    }
    termios tio{};
    if (tcgetattr(fd, &tio) != 0) {
      error = device_ + " is not a serial device (" + errno_text("tcgetattr") + ")";
      ::close(fd);
      return false;
    }
    // One writer per controller: a second `otolith drive` (or a terminal program) cannot open it.
    if (ioctl(fd, TIOCEXCL) != 0) {
      error = errno_text("TIOCEXCL");
      ::close(fd);
      return false;
    }
    cfmakeraw(&tio);  // no echo, no line editing, no CR/LF translation, 8 data bits
    tio.c_cflag &= ~static_cast<tcflag_t>(PARENB | CSTOPB | CSIZE | CRTSCTS);
    tio.c_cflag |= CS8 | CLOCAL | CREAD;                          // 8N1, ignore modem lines
    tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);  // no software flow control
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    const speed_t speed = standard_speed(baud_);
    if (speed != B0) {
      cfsetispeed(&tio, speed);
      cfsetospeed(&tio, speed);
    }
    if (tcsetattr(fd, TCSANOW, &tio) != 0) {
      error = errno_text("tcsetattr");
      ::close(fd);
      return false;
    }
    if (speed == B0 && !set_custom_baud(fd, baud_, error)) {
      ::close(fd);
      return false;
    }
    tcflush(fd, TCIOFLUSH);
    fd_ = fd;
    return true;
  }

 private:
  std::string device_;
  int baud_;
};

class UdpPort : public FdTransport {
 public:
  UdpPort(const std::string& text, const ListenAddress& address) : FdTransport("udp " + text), address_(address) {}

  bool open(std::string& error) override {
    close();
    sockaddr_storage to{};
    socklen_t len = 0;
    const std::string host = address_.host == "localhost" ? "127.0.0.1" : address_.host;
    auto* v4 = reinterpret_cast<sockaddr_in*>(&to);
    auto* v6 = reinterpret_cast<sockaddr_in6*>(&to);
    if (inet_pton(AF_INET, host.c_str(), &v4->sin_addr) == 1) {
      v4->sin_family = AF_INET;
      v4->sin_port = htons(address_.port);
      len = sizeof(sockaddr_in);
    } else if (inet_pton(AF_INET6, host.c_str(), &v6->sin6_addr) == 1) {
      v6->sin6_family = AF_INET6;
      v6->sin6_port = htons(address_.port);
      len = sizeof(sockaddr_in6);
    } else {
      error = "'" + host + "' is not an IP address";
      return false;
    }
    const int fd = ::socket(to.ss_family, SOCK_DGRAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd < 0) {
      error = errno_text("socket");
      return false;
    }
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&to), len) != 0) {
      error = errno_text("connect");
      ::close(fd);
      return false;
    }
    fd_ = fd;
    return true;
  }

  // One frame, one datagram.
  WriteResult write_all(const std::uint8_t* data, std::size_t size, int timeout_ms, std::string& error) override {
    if (fd_ < 0) {
      error = "not open";
      return WriteResult::kError;
    }
    const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
    for (;;) {
      const ssize_t n = ::send(fd_, data, size, 0);
      if (n == static_cast<ssize_t>(size)) return WriteResult::kOk;
      if (n < 0 && errno == EINTR) continue;
      if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
        if (wait_fd(fd_, POLLOUT, deadline) == 1) continue;
        error = "send timed out";
        return WriteResult::kTimeout;
      }
      error = n < 0 ? errno_text("send") : std::string("short datagram");
      return WriteResult::kError;
    }
  }

  std::size_t read_line(char* out, std::size_t capacity, int timeout_ms) override {
    if (fd_ < 0 || capacity < 2) return 0;
    const std::int64_t deadline = monotonic_ns() + static_cast<std::int64_t>(timeout_ms) * 1'000'000;
    for (;;) {
      if (wait_fd(fd_, POLLIN, deadline) != 1) return 0;
      const ssize_t r = ::recv(fd_, out, capacity - 1, 0);
      if (r < 0 && (errno == EINTR || errno == EAGAIN)) continue;
      if (r <= 0) return 0;
      out[r] = '\0';
      return static_cast<std::size_t>(r);
    }
  }

 private:
  ListenAddress address_;
};

}  // namespace

std::unique_ptr<Transport> make_serial_port(const std::string& device, int baud) {
  return std::make_unique<SerialPort>(device, baud);
}

std::unique_ptr<Transport> make_udp_port(const std::string& text, const ListenAddress& address) {
  return std::make_unique<UdpPort>(text, address);
}

}  // namespace otolith::server::drive
