#include "server/drive/protocols.hpp"

#include <cmath>
#include <cstring>
#include <stdexcept>

namespace otolith::server::drive {
namespace {

void put(Frame& out, std::uint8_t b) {
  if (out.size < out.bytes.size()) out.bytes[out.size++] = b;
}

void put_float_le(Frame& out, double value) {
  const float f = static_cast<float>(value);
  std::uint32_t u = 0;
  std::memcpy(&u, &f, sizeof u);
  for (int i = 0; i < 4; ++i) put(out, static_cast<std::uint8_t>(u >> (8 * i)));
}

void put_big_endian(Frame& out, std::uint64_t value, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) put(out, static_cast<std::uint8_t>(value >> (8 * i)));
}

int bytes_for_bits(int bits) {
  return (bits + 7) / 8;
}

std::size_t decimal_digits(std::uint64_t v) {
  std::size_t n = 1;
  while (v >= 10) {
    v /= 10;
    ++n;
  }
  return n;
}

void put_decimal(Frame& out, std::uint64_t v) {
  char digits[24];
  std::size_t n = 0;
  do {
    digits[n++] = static_cast<char>('0' + v % 10);
    v /= 10;
  } while (v != 0);
  while (n > 0) put(out, static_cast<std::uint8_t>(digits[--n]));
}

}  // namespace

const char* protocol_name(Protocol protocol) {
  switch (protocol) {
    case Protocol::kMotion4SimPosition:
      return "motion4sim-position";
    case Protocol::kMotion4SimDirect:
      return "motion4sim-direct";
    case Protocol::kTemplate:
      return "template";
    case Protocol::kOdrive:
      return "odrive";
  }
  return "?";
}

std::optional<Protocol> parse_protocol(const std::string& name) {
  for (Protocol p :
       {Protocol::kMotion4SimPosition, Protocol::kMotion4SimDirect, Protocol::kTemplate, Protocol::kOdrive})
    if (name == protocol_name(p)) return p;
  return std::nullopt;
}

ChannelSpace protocol_space(Protocol protocol) {
  return protocol == Protocol::kMotion4SimPosition ? ChannelSpace::kPose : ChannelSpace::kLegs;
}

void encode_motion4sim_position(const std::array<double, 6>& mm_deg, Frame& out) {
  out.size = 0;
  put(out, 252);
  put(out, 252);
  for (double v : mm_deg) put_float_le(out, v);  // offsets 2, 6, 10, 14, 18, 22
  for (int i = 0; i < 8; ++i) put(out, '0');     // offsets 26, 30: the placeholders "0000" "0000"
  put(out, 10);
  put(out, 13);
}

void encode_motion4sim_direct(const std::array<std::uint32_t, 6>& axes, Frame& out) {
  out.size = 0;
  put(out, 255);
  put(out, 255);
  for (std::uint32_t v : axes) put_big_endian(out, v > kMotion4SimDirectMax ? kMotion4SimDirectMax : v, 3);
  for (int i = 0; i < 6; ++i) put(out, '0');  // axes 7 and 8: "000000"
  put(out, 10);
  put(out, 13);
}

TemplateFrame::TemplateFrame(const std::string& text, int bits, TemplateFormat format) : bits_(bits), format_(format) {
  if (bits != 8 && bits != 10 && bits != 12 && bits != 16 && bits != 24)
    throw std::invalid_argument("bits must be 8, 10, 12, 16 or 24 (got " + std::to_string(bits) + ")");
  if (text.empty()) throw std::invalid_argument("must not be empty");
  const std::uint64_t top = (1ull << bits) - 1;
  const std::size_t placeholder_size =
      format == TemplateFormat::kBinary ? static_cast<std::size_t>(bytes_for_bits(bits)) : decimal_digits(top);
  Piece literal;
  auto flush = [&] {
    if (!literal.literal.empty()) pieces_.push_back(std::move(literal));
    literal = Piece{};
  };
  std::size_t at = 0;
  while (at < text.size()) {
    if (text[at] == '>')
      throw std::invalid_argument("a '>' at character " + std::to_string(at + 1) + " closes nothing");
    if (text[at] != '<') {
      literal.literal.push_back(static_cast<std::uint8_t>(text[at++]));
      continue;
    }
    const std::size_t open = at;
    int depth = 0;
    while (at < text.size() && text[at] == '<') {
      ++depth;
      ++at;
    }
    const std::size_t close = text.find('>', at);
    if (close == std::string::npos)
      throw std::invalid_argument("the '<' at character " + std::to_string(open + 1) + " is never closed");
    const std::string inside = text.substr(at, close - at);
    at = close + 1;
    if (inside.size() == 6 && inside.rfind("Axis", 0) == 0 && inside[5] == 'a' && inside[4] >= '1' &&
        inside[4] <= '6') {
      if (depth != 1) throw std::invalid_argument("<" + inside + "> takes one '<' (its size is set by bits)");
      flush();
      Piece p;
      p.leg = inside[4] - '1';
      used_[static_cast<std::size_t>(p.leg)] = true;
      pieces_.push_back(std::move(p));
      max_size_ += placeholder_size;
      continue;
    }
    if (inside.empty() || inside.size() > 19 || inside.find_first_not_of("0123456789") != std::string::npos)
      throw std::invalid_argument("'<" + inside + ">' at character " + std::to_string(open + 1) +
                                  " is neither <N> (a byte value) nor a placeholder <Axis1a>..<Axis6a>");
    const unsigned long long value = std::stoull(inside);
    const int bytes = depth;
    if (bytes > 8 || (bytes < 8 && value >= (1ull << (8 * bytes))))
      throw std::invalid_argument("<" + std::string(static_cast<std::size_t>(depth) - 1, '<') + inside +
                                  "> at character " + std::to_string(open + 1) + " does not fit in " +
                                  std::to_string(bytes) + " byte(s)");
    for (int i = bytes - 1; i >= 0; --i) literal.literal.push_back(static_cast<std::uint8_t>(value >> (8 * i)));
  }
  flush();
  for (const auto& p : pieces_) max_size_ += p.literal.size();
  if (max_size_ > kMaxFrameBytes)
    throw std::invalid_argument("makes frames of up to " + std::to_string(max_size_) + " bytes (at most " +
                                std::to_string(kMaxFrameBytes) + ")");
  bool any = false;
  for (bool u : used_) any = any || u;
  if (!any) throw std::invalid_argument("has no placeholder <Axis1a>..<Axis6a>: it would send no leg");
}

void TemplateFrame::encode(const std::array<std::uint32_t, 6>& legs, Frame& out) const {
  out.size = 0;
  const std::uint32_t top = max_value();
  for (const Piece& p : pieces_) {
    if (p.leg < 0) {
      for (std::uint8_t b : p.literal) put(out, b);
      continue;
    }
    std::uint32_t v = legs[static_cast<std::size_t>(p.leg)];
    if (v > top) v = top;
    if (format_ == TemplateFormat::kBinary)
      put_big_endian(out, v, bytes_for_bits(bits_));
    else
      put_decimal(out, v);
  }
}

std::uint8_t odrive_checksum(const char* text, std::size_t size) {
  std::uint8_t x = 0;
  for (std::size_t i = 0; i < size; ++i) x = static_cast<std::uint8_t>(x ^ static_cast<std::uint8_t>(text[i]));
  return x;
}

std::size_t format_fixed(double value, int decimals, char* out, std::size_t capacity) {
  if (!std::isfinite(value) || std::abs(value) >= 1e12 || decimals < 0 || decimals > 9) return 0;
  std::int64_t scale = 1;
  for (int i = 0; i < decimals; ++i) scale *= 10;
  const auto scaled = static_cast<std::int64_t>(std::llround(std::abs(value) * static_cast<double>(scale)));
  char digits[32];
  std::size_t n = 0;
  std::int64_t whole = scaled / scale, fraction = scaled % scale;
  for (int i = 0; i < decimals; ++i) {
    digits[n++] = static_cast<char>('0' + fraction % 10);
    fraction /= 10;
  }
  if (decimals > 0) digits[n++] = '.';
  do {
    digits[n++] = static_cast<char>('0' + whole % 10);
    whole /= 10;
  } while (whole != 0);
  if (value < 0 && scaled != 0) digits[n++] = '-';
  if (n > capacity) return 0;
  for (std::size_t i = 0; i < n; ++i) out[i] = digits[n - 1 - i];
  return n;
}

void append_odrive_line(OdriveCommand command, int motor, double position, double second, int decimals, bool checksum,
                        Frame& out) {
  char line[96];
  std::size_t n = 0;
  line[n++] = command == OdriveCommand::kP ? 'p' : 'q';
  line[n++] = ' ';
  line[n++] = static_cast<char>('0' + (motor & 1));
  line[n++] = ' ';
  n += format_fixed(position, decimals, line + n, 30);
  line[n++] = ' ';
  n += format_fixed(second, decimals, line + n, 30);
  if (command == OdriveCommand::kP) {  // torque_ff 0 (the document's `p 0 -2 0 0`); q: no torque limit
    line[n++] = ' ';
    line[n++] = '0';
  }
  if (checksum) {
    line[n++] = ' ';
    const std::uint8_t cs = odrive_checksum(line, n);
    line[n++] = '*';
    char digits[4];
    const std::size_t d = format_fixed(cs, 0, digits, sizeof digits);
    for (std::size_t i = 0; i < d; ++i) line[n++] = digits[i];
  }
  line[n++] = '\n';
  for (std::size_t i = 0; i < n; ++i) put(out, static_cast<std::uint8_t>(line[i]));
}

bool parse_odrive_feedback(const char* line, std::size_t size, double& position, double& velocity) {
  char text[128];
  if (size == 0 || size >= sizeof text) return false;
  std::memcpy(text, line, size);
  text[size] = '\0';
  while (size > 0 && (text[size - 1] == '\n' || text[size - 1] == '\r')) text[--size] = '\0';
  if (char* star = std::strchr(text, '*')) {
    char* end = nullptr;
    const long cs = std::strtol(star + 1, &end, 10);
    if (end == star + 1 || cs != odrive_checksum(text, static_cast<std::size_t>(star - text))) return false;
    *star = '\0';
  }
  char* end = nullptr;
  position = std::strtod(text, &end);
  if (end == text) return false;
  char* end2 = nullptr;
  velocity = std::strtod(end, &end2);
  if (end2 == end) return false;
  while (*end2 == ' ') ++end2;
  return *end2 == '\0' && std::isfinite(position) && std::isfinite(velocity);
}

}  // namespace otolith::server::drive
