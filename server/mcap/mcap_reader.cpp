#include "server/mcap/mcap_reader.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>

#include "controllers/core/text_input.hpp"

namespace otolith::mcap {
namespace {
constexpr std::uint64_t kRecordHeader = 1 + 8;

// Bounds-checked little-endian reads over one record's content.
class Cursor {
 public:
  Cursor(const char* data, std::uint64_t size, const std::string& where) : p_(data), size_(size), where_(where) {}
  std::uint8_t u8() { return static_cast<std::uint8_t>(*take(1)); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(take(2), 2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(take(4), 4)); }
  std::uint64_t u64() { return le(take(8), 8); }
  std::string string() {
    const std::uint32_t n = u32();
    const char* s = take(n);
    return std::string(s, n);
  }
  std::string rest() {
    const std::uint64_t n = size_ - at_;
    const char* s = take(n);
    return std::string(s, static_cast<std::size_t>(n));
  }
  std::uint64_t left() const { return size_ - at_; }
  const char* take(std::uint64_t n) {
    if (n > size_ - at_) throw McapError(where_ + ": a field runs past the end of its record");
    const char* s = p_ + at_;
    at_ += n;
    return s;
  }

 private:
  static std::uint64_t le(const char* s, int n) {
    std::uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[i]);
    return v;
  }
  const char* p_;
  std::uint64_t size_, at_ = 0;
  std::string where_;
};

bool ends_with_footer(const std::string& bytes) {
  constexpr std::size_t kTail = kRecordHeader + 20 + sizeof kMagic;
  if (bytes.size() < sizeof kMagic + kTail) return false;
  const char* tail = bytes.data() + bytes.size() - kTail;
  if (std::memcmp(tail + kTail - sizeof kMagic, kMagic, sizeof kMagic) != 0) return false;
  Cursor c(tail, kRecordHeader, "");
  return c.u8() == static_cast<std::uint8_t>(Opcode::kFooter) && c.u64() == 20;
}

std::string at(const std::string& name, std::uint64_t offset) {
  return name + ": byte " + std::to_string(offset);
}

void read_message(Cursor c, McapContents& out, const std::map<std::uint16_t, std::string>& topics,
                  const ReadOptions& options, const std::string& where) {
  MessageRecord m;
  m.channel_id = c.u16();
  m.sequence = c.u32();
  m.log_time_ns = c.u64();
  m.publish_time_ns = c.u64();
  const auto topic = topics.find(m.channel_id);
  if (topic == topics.end())
    throw McapError(where + ": a message on channel " + std::to_string(m.channel_id) +
                    ", which no Channel record defined before it");
  if (!options.topic.empty() && topic->second != options.topic) return;
  m.data = c.rest();
  out.messages.push_back(std::move(m));
}

// Records of [begin, end) of `bytes`. Returns the end of the last whole record; stops at Data End
// or the footer (setting *stop).
std::uint64_t read_records(const std::string& bytes, std::uint64_t begin, std::uint64_t end, bool in_chunk,
                           const std::string& name, McapContents& out, std::map<std::uint16_t, std::string>& topics,
                           const ReadOptions& options, bool& stop, std::uint64_t chunk_base = 0) {
  std::uint64_t pos = begin;
  while (pos < end && !stop) {
    const std::string where =
        in_chunk ? at(name, chunk_base) + " (in the chunk, record at " + std::to_string(pos - begin) + ")"
                 : at(name, pos);
    if (end - pos < kRecordHeader) {
      if (in_chunk) throw McapError(where + ": a record header cut short inside a chunk");
      return pos;  // cut short
    }
    Cursor head(bytes.data() + pos, kRecordHeader, where);
    const std::uint8_t opcode = head.u8();
    const auto op = static_cast<Opcode>(opcode);
    const std::uint64_t length = head.u64();
    if (opcode == 0) {  // no record has opcode 0: zeros (a sparse file's hole), not data
      if (in_chunk) throw McapError(where + ": opcode 0 inside a chunk");
      return pos;  // the file's records end here
    }
    if (length > end - pos - kRecordHeader) {
      if (in_chunk) throw McapError(where + ": a record longer than its chunk");
      return pos;  // cut short
    }
    Cursor c(bytes.data() + pos + kRecordHeader, length, where);
    switch (op) {
      case Opcode::kHeader:
        if (in_chunk) throw McapError(where + ": a Header inside a chunk");
        out.profile = c.string();
        out.library = c.string();
        break;
      case Opcode::kSchema: {
        SchemaInfo s;
        s.id = c.u16();
        s.name = c.string();
        s.encoding = c.string();
        s.data = c.string();
        bool known = false;
        for (const auto& other : out.schemas) known = known || other.id == s.id;
        if (!known) out.schemas.push_back(std::move(s));
        break;
      }
      case Opcode::kChannel: {
        ChannelInfo ch;
        ch.id = c.u16();
        ch.schema_id = c.u16();
        ch.topic = c.string();
        ch.message_encoding = c.string();
        const std::uint32_t map_bytes = c.u32();
        Cursor map(c.take(map_bytes), map_bytes, where);
        while (map.left() > 0) {
          std::string key = map.string();
          ch.metadata.emplace_back(std::move(key), map.string());
        }
        if (topics.emplace(ch.id, ch.topic).second) out.channels.push_back(std::move(ch));
        break;
      }
      case Opcode::kMessage:
        read_message(c, out, topics, options, where);
        break;
      case Opcode::kChunk: {
        if (in_chunk) throw McapError(where + ": a chunk inside a chunk");
        c.u64();  // message_start_time
        c.u64();  // message_end_time
        const std::uint64_t uncompressed_size = c.u64();
        const std::uint32_t crc = c.u32();
        const std::string compression = c.string();
        const std::uint64_t records = c.u64();
        if (!compression.empty())
          throw McapError(where + ": a chunk compressed with '" + printable(compression) +
                          "': only uncompressed MCAP files are read");
        const char* data = c.take(records);
        if (records != uncompressed_size) throw McapError(where + ": chunk size fields disagree");
        if (crc != 0 && crc32(data, records) != crc)
          throw McapError(where + ": the chunk's CRC does not match its records");
        const std::uint64_t first = static_cast<std::uint64_t>(data - bytes.data());
        bool inner_stop = false;
        read_records(bytes, first, first + records, true, name, out, topics, options, inner_stop, pos);
        break;
      }
      case Opcode::kDataEnd:
      case Opcode::kFooter:
        if (in_chunk) throw McapError(where + ": a Data End or Footer inside a chunk");
        stop = true;
        break;
      default:
        break;  // indexes, attachments, metadata, statistics: not needed to read the messages
    }
    pos += kRecordHeader + length;
  }
  return pos;
}
}  // namespace

McapContents parse_mcap(const std::string& bytes, const std::string& name, const ReadOptions& options) {
  McapContents out;
  out.file_size = bytes.size();
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0)
    throw McapError(name + ": not an MCAP file (it does not begin with the MCAP magic bytes)");
  if (bytes.size() < sizeof kMagic + kRecordHeader || bytes[sizeof kMagic] != static_cast<char>(Opcode::kHeader))
    throw McapError(name + ": not an MCAP file (no Header record after the magic bytes)");
  std::map<std::uint16_t, std::string> topics;
  bool stop = false;
  const std::uint64_t end = read_records(bytes, sizeof kMagic, bytes.size(), false, name, out, topics, options, stop);
  out.valid_size = end;
  if (stop) {
    // Data End (or a footer) reached: the summary follows; the file is complete if it ends with
    // a footer and the magic.
    out.complete = ends_with_footer(bytes);
  }
  if (!out.complete && !options.allow_truncated)
    throw McapError(name + ": the MCAP file is incomplete (cut short after byte " + std::to_string(end) +
                    ": no Data End, summary and footer)");
  return out;
}

McapContents read_mcap(const std::string& path, const ReadOptions& options, std::uint64_t max_bytes) {
  if (const char* why = unreadable_file_reason(path)) throw McapError(printable(path) + ": " + why);
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw McapError(printable(path) + ": cannot be read");
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes)
    throw McapError(printable(path) + ": larger than " + std::to_string(max_bytes) + " bytes");
  std::ifstream in(path, std::ios::binary);
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (!in && !in.eof()) throw McapError(printable(path) + ": cannot be read");
  return parse_mcap(bytes.str(), printable(path), options);
}

namespace {
// The directory of `path` opened for the duration of a call (O_DIRECTORY; its last component as given).
class ParentDirectory {
 public:
  explicit ParentDirectory(const std::string& path) {
    const auto slash = path.rfind('/');
    dir_ = slash == std::string::npos ? "." : slash == 0 ? "/" : path.substr(0, slash);
    name_ = slash == std::string::npos ? path : path.substr(slash + 1);
    fd_ = ::open(dir_.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  }
  ~ParentDirectory() {
    if (fd_ >= 0) ::close(fd_);
  }
  ParentDirectory(const ParentDirectory&) = delete;
  ParentDirectory& operator=(const ParentDirectory&) = delete;
  int fd() const { return fd_; }
  const std::string& name() const { return name_; }

 private:
  std::string dir_, name_;
  int fd_ = -1;
};

bool pread_all(int fd, char* data, std::uint64_t size, std::uint64_t offset) {
  std::uint64_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd, data + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    done += static_cast<std::uint64_t>(n);
  }
  return true;
}

bool write_bytes(int fd, const std::string& bytes, int& error) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      error = n < 0 ? errno : EIO;
      return false;
    }
    done += static_cast<std::size_t>(n);
  }
  return true;
}

std::uint64_t le64(const char* s) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[i]);
  return v;
}

constexpr std::uint64_t kMaxRecoveredRecord = std::uint64_t{64} << 20;  // our chunks are 256 KiB
}  // namespace

bool mcap_has_footer_at(int dir_fd, const std::string& name) {
  const int fd = ::openat(dir_fd, name.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOFOLLOW | O_NOCTTY);
  if (fd < 0) return false;
  struct stat st {};
  std::string tail(kRecordHeader + 20 + sizeof kMagic, '\0');
  bool ok = ::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) &&
            static_cast<std::uint64_t>(st.st_size) >= sizeof kMagic + tail.size() &&
            pread_all(fd, tail.data(), tail.size(), static_cast<std::uint64_t>(st.st_size) - tail.size());
  ::close(fd);
  if (!ok) return false;
  std::string with_room(sizeof kMagic, '\0');
  return ends_with_footer(with_room + tail);
}

bool mcap_has_footer(const std::string& path) {
  const ParentDirectory dir(path);
  return dir.fd() >= 0 && mcap_has_footer_at(dir.fd(), dir.name());
}

std::uint64_t recover_mcap_at(int dir_fd, const std::string& name, const std::string& display) {
  const std::string shown = printable(display);
  const int in = ::openat(dir_fd, name.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOFOLLOW | O_NOCTTY);
  if (in < 0) throw McapError(shown + ": cannot be read: " + std::strerror(errno));
  struct FdCloser {
    int fd;
    ~FdCloser() { ::close(fd); }
  } close_in{in};
  struct stat st {};
  if (::fstat(in, &st) != 0 || !S_ISREG(st.st_mode)) throw McapError(shown + ": not a regular file");
  const auto size = static_cast<std::uint64_t>(st.st_size);
  // Magic and Header first: the profile and library the rewritten file keeps.
  std::string head(sizeof kMagic + kRecordHeader, '\0');
  if (size < head.size() || !pread_all(in, head.data(), head.size(), 0) ||
      std::memcmp(head.data(), kMagic, sizeof kMagic) != 0)
    throw McapError(shown + ": not an MCAP file (it does not begin with the MCAP magic bytes)");
  const std::uint64_t header_length = le64(head.data() + sizeof kMagic + 1);
  if (head[sizeof kMagic] != static_cast<char>(Opcode::kHeader) || header_length > (1u << 20) ||
      header_length > size - head.size())
    throw McapError(shown + ": not an MCAP file (no Header record after the magic bytes)");
  std::string record(head.substr(sizeof kMagic));
  record.resize(kRecordHeader + header_length);
  if (!pread_all(in, record.data() + kRecordHeader, header_length, head.size()))
    throw McapError(shown + ": cannot be read");
  McapContents found;
  std::map<std::uint16_t, std::string> topics;
  ReadOptions options;
  options.allow_truncated = true;
  bool stop = false;
  read_records(record, 0, record.size(), false, shown, found, topics, options, stop);

  const std::string tmp = name + ".recover.tmp";
  ::unlinkat(dir_fd, tmp.c_str(), 0);
  const int out = ::openat(dir_fd, tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
  if (out < 0) throw McapError(shown + ": cannot write " + printable(tmp) + ": " + std::strerror(errno));
  int error = 0;
  Writer writer(found.profile, found.library);
  std::map<std::uint16_t, std::uint16_t> schema_ids, channel_ids;
  std::size_t schemas_added = 0, channels_added = 0;
  std::uint64_t kept = 0;
  // Record by record from the Header on; stops at the first that is not whole and sound (cut
  // short, past the end, a hole of zeros — opcode 0 is no record —, a bad CRC, Data End).
  std::uint64_t pos = sizeof kMagic + kRecordHeader + header_length;
  while (error == 0 && pos + kRecordHeader <= size) {
    char h[kRecordHeader];
    if (!pread_all(in, h, kRecordHeader, pos)) break;
    const auto op = static_cast<Opcode>(static_cast<unsigned char>(h[0]));
    const std::uint64_t length = le64(h + 1);
    if (h[0] == 0 || length > size - pos - kRecordHeader) break;
    if (op == Opcode::kDataEnd || op == Opcode::kFooter || op == Opcode::kHeader) break;
    if (op == Opcode::kSchema || op == Opcode::kChannel || op == Opcode::kMessage || op == Opcode::kChunk) {
      if (length > kMaxRecoveredRecord) break;
      record.assign(h, kRecordHeader);
      record.resize(kRecordHeader + length);
      if (!pread_all(in, record.data() + kRecordHeader, length, pos + kRecordHeader)) break;
      try {
        read_records(record, 0, record.size(), false, shown, found, topics, options, stop, pos);
      } catch (const McapError&) {
        break;
      }
      for (; schemas_added < found.schemas.size(); ++schemas_added) {
        const SchemaInfo& s = found.schemas[schemas_added];
        schema_ids[s.id] = writer.add_schema(s.name, s.encoding, s.data);
      }
      for (; channels_added < found.channels.size(); ++channels_added) {
        const ChannelInfo& c = found.channels[channels_added];
        const auto schema = schema_ids.find(c.schema_id);
        channel_ids[c.id] = writer.add_channel(schema == schema_ids.end() ? 0 : schema->second, c.topic,
                                               c.message_encoding, c.metadata);
      }
      for (const auto& m : found.messages) {
        writer.add_message(channel_ids[m.channel_id], m.log_time_ns, m.publish_time_ns, m.data);
        if (writer.open_chunk_bytes() >= (std::size_t{256} << 10)) writer.end_chunk();
        ++kept;
      }
      found.messages.clear();
      if (writer.out().size() >= (std::size_t{1} << 20)) {
        write_bytes(out, writer.out(), error);
        writer.out().clear();
      }
    }
    pos += kRecordHeader + length;
  }
  writer.finish();
  if (error == 0) write_bytes(out, writer.out(), error);
  if (error == 0 && ::fsync(out) != 0) error = errno;
  if (::close(out) != 0 && error == 0) error = errno;
  if (error == 0 && ::renameat(dir_fd, tmp.c_str(), dir_fd, name.c_str()) != 0) error = errno;
  if (error != 0) {
    ::unlinkat(dir_fd, tmp.c_str(), 0);
    throw McapError(shown + ": cannot rewrite it: " + std::strerror(error));
  }
  ::fsync(dir_fd);
  return kept;
}

std::uint64_t recover_mcap(const std::string& path) {
  const ParentDirectory dir(path);
  if (dir.fd() < 0) throw McapError(printable(path) + ": its directory cannot be opened: " + std::strerror(errno));
  return recover_mcap_at(dir.fd(), dir.name(), path);
}

}  // namespace otolith::mcap
