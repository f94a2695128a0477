// Reads the MCAP files Otolith writes (mcap_writer.hpp), and any other uncompressed MCAP file:
// a sequential scan of the data section, messages inside chunks included. It is what `otolith sim
// --mcap` reads and what the session recorder recovers a file with that a crash left without its
// summary. (The test suite checks our files with an independent reader, @mcap/core.)
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "server/mcap/mcap_writer.hpp"

namespace otolith::mcap {

/// "FILE: reason" (with the byte offset where it applies).
class McapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct SchemaInfo {
  std::uint16_t id = 0;
  std::string name, encoding, data;
};
struct ChannelInfo {
  std::uint16_t id = 0, schema_id = 0;
  std::string topic, message_encoding;
  Metadata metadata;
};
struct MessageRecord {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0, publish_time_ns = 0;
  std::string data;
};

struct McapContents {
  std::string profile, library;
  std::vector<SchemaInfo> schemas;
  std::vector<ChannelInfo> channels;
  std::vector<MessageRecord> messages;  ///< in file order
  bool complete = false;                ///< Data End, footer and trailing magic present
  std::uint64_t file_size = 0;
  std::uint64_t valid_size = 0;  ///< bytes up to the end of the last whole record read
};

struct ReadOptions {
  /// A file cut short (no footer, a record past the end) is read up to its last whole record
  /// instead of being refused.
  bool allow_truncated = false;
  /// Only messages of this topic are kept ("" = all).
  std::string topic;
};

/// Parses `bytes` (the whole file); `name` stands for the file in errors. Throws McapError for a
/// file that is not MCAP, a malformed record, a chunk CRC mismatch or a compressed chunk.
McapContents parse_mcap(const std::string& bytes, const std::string& name, const ReadOptions& options = {});
/// Reads a regular file of at most `max_bytes` and parses it.
McapContents read_mcap(const std::string& path, const ReadOptions& options = {},
                       std::uint64_t max_bytes = std::uint64_t{4} << 30);

/// Rewrites a file left without its summary (a crash, a failed write) from its whole records, as a
/// complete, indexed file (temporary file created exclusively, fsync, rename). The file is read
/// record by record, never whole: memory stays at one record (at most 64 MiB; ours are 256 KiB
/// chunks) and the rewritten file's open chunk, and the scan ends at the first record that is not
/// whole and sound — cut short, running past the end, a bad CRC, or opcode 0 (no record has it:
/// the hole of a sparse file, `truncate -s 1G`, ends it at once). Returns the messages kept.
/// Throws McapError (the file is then unchanged).
std::uint64_t recover_mcap(const std::string& path);
/// The same for `name` in the directory open as `dir_fd`, never following a symbolic link
/// (O_NOFOLLOW); `display` names it in errors.
std::uint64_t recover_mcap_at(int dir_fd, const std::string& name, const std::string& display);

/// True when the file ends with a footer and the magic (a cheap check: the last 37 bytes).
bool mcap_has_footer(const std::string& path);
/// The same for `name` in `dir_fd`; false for a symbolic link.
bool mcap_has_footer_at(int dir_fd, const std::string& name);

}  // namespace otolith::mcap
