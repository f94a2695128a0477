// Where the frames go: a serial port (termios: raw, 8 data bits, no parity, 1 stop bit, no flow
// control, the configured baud rate; the port opened exclusively) or a UDP destination. Both are
// used by one writer thread each (output_writer.hpp), never by the output loop: a write may block.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "server/config/server_config.hpp"

namespace otolith::server::drive {

enum class WriteResult { kOk, kError, kTimeout };

class Transport {
 public:
  virtual ~Transport() = default;
  /// "/dev/ttyUSB0" or "udp 192.168.1.20:7000".
  virtual const std::string& name() const = 0;
  /// Opens (or reopens after close()). False with the reason in `error`.
  virtual bool open(std::string& error) = 0;
  virtual void close() = 0;
  virtual bool is_open() const = 0;
  /// Writes all of `size` bytes within `timeout_ms`; kError with the reason in `error`.
  virtual WriteResult write_all(const std::uint8_t* data, std::size_t size, int timeout_ms, std::string& error) = 0;
  /// Reads one line (to '\n', which is kept) within `timeout_ms` into `out` (NUL-terminated);
  /// returns its length, 0 on timeout or error.
  virtual std::size_t read_line(char* out, std::size_t capacity, int timeout_ms) = 0;
  /// Discards whatever the other end sent and was not read.
  virtual void discard_input() = 0;
};

/// A serial device. Non-standard rates (Motion4Sim's 250000) are set with termios2 (BOTHER).
std::unique_ptr<Transport> make_serial_port(const std::string& device, int baud);
/// A connected UDP socket to `address` (so an ICMP "port unreachable" is reported as an error).
std::unique_ptr<Transport> make_udp_port(const std::string& text, const ListenAddress& address);

/// termios2 (asm/termbits.h, which cannot be included next to <termios.h>): sets an arbitrary
/// input and output rate on an open tty. False with the reason in `error`.
bool set_custom_baud(int fd, int baud, std::string& error);

}  // namespace otolith::server::drive
