// A small MCAP writer (https://mcap.dev/spec, major version 0), hand-written because Debian 12
// packages no C++ MCAP library. Uncompressed, chunked and indexed: messages go into Chunk records,
// each followed by one Message Index per channel; finish() writes Data End (with the data
// section's CRC), the summary (schemas, channels, statistics, chunk indexes), the summary offsets
// and the footer (with the summary's CRC), so a reader can seek by time without a full scan.
//
// The writer does no I/O: every record is appended to out(), in file order; the caller writes
// those bytes and clears out() (the session recorder writes them with its CSV's durability rules).
// Because a chunk is emitted only whole, a file cut after any write that succeeded ends at a
// record boundary; mcap_reader.hpp recovers such a file.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "server/mcap/crc32.hpp"

namespace otolith::mcap {

/// The file's first and last eight bytes: 0x89 'M' 'C' 'A' 'P' '0' '\r' '\n'.
inline constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

/// Record opcodes of the spec.
enum class Opcode : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

/// Little-endian primitives of the spec, appended to a byte string.
namespace encode {
void u8(std::string& out, std::uint8_t v);
void u16(std::string& out, std::uint16_t v);
void u32(std::string& out, std::uint32_t v);
void u64(std::string& out, std::uint64_t v);
void string(std::string& out, std::string_view s);  ///< uint32 byte length, then the bytes
/// A record: opcode, uint64 content length, content.
void record(std::string& out, Opcode op, std::string_view content);
}  // namespace encode

using Metadata = std::vector<std::pair<std::string, std::string>>;

class Writer {
 public:
  /// Magic and Header (profile "" = no well-known profile; library names the writer).
  Writer(std::string_view profile, std::string_view library);

  /// A Schema record in the data section (and in the summary later). Returns its id (1, 2, ...).
  std::uint16_t add_schema(std::string_view name, std::string_view encoding, std::string_view data);
  /// A Channel record in the data section (and in the summary later). Returns its id (0, 1, ...).
  std::uint16_t add_channel(std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding,
                            const Metadata& metadata = {});
  /// A Message into the open chunk (a chunk is opened by the first message after end_chunk()).
  /// Log times should not decrease (readers then need not sort).
  void add_message(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                   std::string_view data);
  /// Appends the open chunk, if any, and its message indexes to out().
  void end_chunk();
  /// end_chunk(), Data End, summary, summary offsets, footer, magic. Nothing may follow.
  void finish();

  /// Bytes to append to the file, in order; the caller writes and clears them.
  std::string& out() { return out_; }
  /// Bytes handed out so far (written or still in out()): the file's size once out() is written.
  std::uint64_t size() const { return position_; }
  std::size_t open_chunk_bytes() const { return chunk_.size(); }
  std::uint64_t message_count() const { return message_count_; }
  bool finished() const { return finished_; }

 private:
  struct SchemaRecord {
    std::uint16_t id;
    std::string content;
  };
  struct ChannelRecord {
    std::uint16_t id;
    std::string content;
    std::uint32_t sequence = 0;
    std::uint64_t count = 0;
  };
  struct ChunkIndexEntry {
    std::uint64_t start_ns, end_ns, offset, length, records_size, index_length;
    std::map<std::uint16_t, std::uint64_t> index_offsets;
  };
  void emit(Opcode op, std::string_view content);  // to out(), CRC of the section updated

  std::string out_;
  std::uint64_t position_ = 0;  // file offset of the next emitted byte
  Crc32 crc_;                   // data section, then summary
  std::vector<SchemaRecord> schemas_;
  std::vector<ChannelRecord> channels_;
  std::vector<ChunkIndexEntry> chunk_indexes_;
  std::string chunk_;  // records of the open chunk
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>>
      chunk_messages_;  // channel → (time, offset)
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  std::uint64_t message_count_ = 0, start_ns_ = 0, end_ns_ = 0;
  bool finished_ = false;
};

}  // namespace otolith::mcap
