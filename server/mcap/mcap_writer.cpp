#include "server/mcap/mcap_writer.hpp"

#include <algorithm>
#include <stdexcept>

namespace otolith::mcap {
namespace encode {
void u8(std::string& out, std::uint8_t v) {
  out.push_back(static_cast<char>(v));
}
void u16(std::string& out, std::uint16_t v) {
  for (int i = 0; i < 2; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}
void u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}
void u64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}
void string(std::string& out, std::string_view s) {
  u32(out, static_cast<std::uint32_t>(s.size()));
  out.append(s.data(), s.size());
}
void record(std::string& out, Opcode op, std::string_view content) {
  u8(out, static_cast<std::uint8_t>(op));
  u64(out, content.size());
  out.append(content.data(), content.size());
}
}  // namespace encode

Writer::Writer(std::string_view profile, std::string_view library) {
  out_.append(kMagic, sizeof kMagic);
  crc_.update(kMagic, sizeof kMagic);
  position_ = sizeof kMagic;
  std::string header;
  encode::string(header, profile);
  encode::string(header, library);
  emit(Opcode::kHeader, header);
}

void Writer::emit(Opcode op, std::string_view content) {
  const std::size_t before = out_.size();
  encode::record(out_, op, content);
  crc_.update(out_.data() + before, out_.size() - before);
  position_ += out_.size() - before;
}

std::uint16_t Writer::add_schema(std::string_view name, std::string_view encoding, std::string_view data) {
  if (finished_) throw std::logic_error("mcap::Writer: add_schema after finish");
  const auto id = static_cast<std::uint16_t>(schemas_.size() + 1);  // 0 means "no schema"
  std::string content;
  encode::u16(content, id);
  encode::string(content, name);
  encode::string(content, encoding);
  encode::string(content, data);  // uint32 length-prefixed bytes
  emit(Opcode::kSchema, content);
  schemas_.push_back({id, std::move(content)});
  return id;
}

std::uint16_t Writer::add_channel(std::uint16_t schema_id, std::string_view topic, std::string_view message_encoding,
                                  const Metadata& metadata) {
  if (finished_) throw std::logic_error("mcap::Writer: add_channel after finish");
  const auto id = static_cast<std::uint16_t>(channels_.size());
  std::string content, map;
  encode::u16(content, id);
  encode::u16(content, schema_id);
  encode::string(content, topic);
  encode::string(content, message_encoding);
  for (const auto& [key, value] : metadata) {
    encode::string(map, key);
    encode::string(map, value);
  }
  encode::string(content, map);  // Map<string, string>: uint32 byte length, then the entries
  emit(Opcode::kChannel, content);
  channels_.push_back({id, std::move(content)});
  return id;
}

void Writer::add_message(std::uint16_t channel_id, std::uint64_t log_time_ns, std::uint64_t publish_time_ns,
                         std::string_view data) {
  if (finished_) throw std::logic_error("mcap::Writer: add_message after finish");
  if (channel_id >= channels_.size()) throw std::invalid_argument("mcap::Writer: unknown channel");
  ChannelRecord& channel = channels_[channel_id];
  if (chunk_.empty()) chunk_start_ns_ = chunk_end_ns_ = log_time_ns;
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  if (message_count_ == 0) start_ns_ = end_ns_ = log_time_ns;
  start_ns_ = std::min(start_ns_, log_time_ns);
  end_ns_ = std::max(end_ns_, log_time_ns);
  chunk_messages_[channel_id].emplace_back(log_time_ns, chunk_.size());
  encode::u8(chunk_, static_cast<std::uint8_t>(Opcode::kMessage));
  encode::u64(chunk_, 2 + 4 + 8 + 8 + data.size());
  encode::u16(chunk_, channel_id);
  encode::u32(chunk_, channel.sequence++);
  encode::u64(chunk_, log_time_ns);
  encode::u64(chunk_, publish_time_ns);
  chunk_.append(data.data(), data.size());  // the rest of the record, no length prefix
  ++channel.count;
  ++message_count_;
}

void Writer::end_chunk() {
  if (chunk_.empty()) return;
  ChunkIndexEntry index{};
  index.start_ns = chunk_start_ns_;
  index.end_ns = chunk_end_ns_;
  index.offset = position_;
  index.records_size = chunk_.size();
  std::string content;
  content.reserve(chunk_.size() + 64);
  encode::u64(content, chunk_start_ns_);
  encode::u64(content, chunk_end_ns_);
  encode::u64(content, chunk_.size());                        // uncompressed_size
  encode::u32(content, crc32(chunk_.data(), chunk_.size()));  // uncompressed_crc
  encode::string(content, "");                                // compression: none
  encode::u64(content, chunk_.size());                        // records: uint64 length, then the records
  content += chunk_;
  emit(Opcode::kChunk, content);
  index.length = position_ - index.offset;
  const std::uint64_t indexes_start = position_;
  for (const auto& [channel, entries] : chunk_messages_) {
    index.index_offsets[channel] = position_;
    std::string m;
    encode::u16(m, channel);
    encode::u32(m, static_cast<std::uint32_t>(entries.size() * 16));  // Array<Tuple<u64, u64>>: byte length
    for (const auto& [time, offset] : entries) {
      encode::u64(m, time);
      encode::u64(m, offset);
    }
    emit(Opcode::kMessageIndex, m);
  }
  index.index_length = position_ - indexes_start;
  chunk_indexes_.push_back(std::move(index));
  chunk_.clear();
  chunk_messages_.clear();
}

void Writer::finish() {
  if (finished_) return;
  end_chunk();
  std::string data_end;
  encode::u32(data_end, crc_.value());  // every byte before Data End, the magic included
  emit(Opcode::kDataEnd, data_end);
  crc_.reset();  // from here: the summary's CRC

  struct Group {
    Opcode op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  const std::uint64_t summary_start = position_;
  auto group = [&](Opcode op, auto&& body) {
    const std::uint64_t start = position_;
    body();
    if (position_ > start) groups.push_back({op, start, position_ - start});
  };
  group(Opcode::kSchema, [&] {
    for (const auto& s : schemas_) emit(Opcode::kSchema, s.content);
  });
  group(Opcode::kChannel, [&] {
    for (const auto& c : channels_) emit(Opcode::kChannel, c.content);
  });
  group(Opcode::kStatistics, [&] {
    std::string s, counts;
    encode::u64(s, message_count_);
    encode::u16(s, static_cast<std::uint16_t>(schemas_.size()));
    encode::u32(s, static_cast<std::uint32_t>(channels_.size()));
    encode::u32(s, 0);  // attachments
    encode::u32(s, 0);  // metadata
    encode::u32(s, static_cast<std::uint32_t>(chunk_indexes_.size()));
    encode::u64(s, start_ns_);
    encode::u64(s, end_ns_);
    for (const auto& c : channels_) {
      encode::u16(counts, c.id);
      encode::u64(counts, c.count);
    }
    encode::string(s, counts);  // Map<uint16, uint64>
    emit(Opcode::kStatistics, s);
  });
  group(Opcode::kChunkIndex, [&] {
    for (const auto& c : chunk_indexes_) {
      std::string s, offsets;
      encode::u64(s, c.start_ns);
      encode::u64(s, c.end_ns);
      encode::u64(s, c.offset);
      encode::u64(s, c.length);
      for (const auto& [channel, offset] : c.index_offsets) {
        encode::u16(offsets, channel);
        encode::u64(offsets, offset);
      }
      encode::string(s, offsets);  // Map<uint16, uint64>
      encode::u64(s, c.index_length);
      encode::string(s, "");           // compression
      encode::u64(s, c.records_size);  // compressed_size
      encode::u64(s, c.records_size);  // uncompressed_size
      emit(Opcode::kChunkIndex, s);
    }
  });
  const std::uint64_t summary_offset_start = position_;
  for (const Group& g : groups) {
    std::string s;
    encode::u8(s, static_cast<std::uint8_t>(g.op));
    encode::u64(s, g.start);
    encode::u64(s, g.length);
    emit(Opcode::kSummaryOffset, s);
  }
  // Footer: its CRC covers the summary, the summary offsets and the footer up to the CRC itself.
  std::string footer;
  encode::u8(footer, static_cast<std::uint8_t>(Opcode::kFooter));
  encode::u64(footer, 8 + 8 + 4);
  encode::u64(footer, summary_start);
  encode::u64(footer, summary_offset_start);
  crc_.update(footer.data(), footer.size());
  encode::u32(footer, crc_.value());
  footer.append(kMagic, sizeof kMagic);
  out_ += footer;
  position_ += footer.size();
  finished_ = true;
}

}  // namespace otolith::mcap
