// The hand-written MCAP writer against the spec's byte layouts (https://mcap.dev/spec), computed
// by hand here, and the reader/recovery against files cut short. (An independent reader,
// @mcap/core, checks whole files in tests/browser/mcap.test.mjs.)
#include <gtest/gtest.h>

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "server/mcap/crc32.hpp"
#include "server/mcap/mcap_reader.hpp"
#include "server/mcap/mcap_writer.hpp"
#include "tests/common/scratch_path.hpp"

using namespace otolith::mcap;

namespace {
std::string bytes(std::initializer_list<int> v) {
  std::string s;
  for (int b : v) s.push_back(static_cast<char>(b));
  return s;
}
// `n` little-endian bytes of v, written out independently of the writer's encoder.
std::string le(std::uint64_t v, int n) {
  std::string s;
  for (int i = 0; i < n; ++i) s.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
  return s;
}
std::uint64_t u64_at(const std::string& s, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(s[at + static_cast<std::size_t>(i)]);
  return v;
}
std::uint32_t u32_at(const std::string& s, std::size_t at) {
  return static_cast<std::uint32_t>(u64_at(s + std::string(8, '\0'), at) & 0xFFFFFFFFu);
}
std::string temp_file(const std::string& name) {
  return otolith::testing::scratch_path(name);
}
}  // namespace

TEST(Crc32, MatchesThePublishedCheckValues) {
  // The CRC-32/ISO-HDLC check value of "123456789", and of the empty string.
  EXPECT_EQ(crc32("123456789", 9), 0xCBF43926u);
  EXPECT_EQ(crc32("", 0), 0u);
  Crc32 pieces;  // in pieces, the same
  pieces.update("1234", 4);
  pieces.update("56789", 5);
  EXPECT_EQ(pieces.value(), 0xCBF43926u);
}

TEST(McapWriter, BeginsWithTheMagicAndAHeaderRecordLaidOutByHand) {
  Writer dut("", "x");
  // magic; opcode 0x01; content length 9 (uint64 LE); profile "" (uint32 0); library "x" (uint32 1, 'x')
  const std::string expected =
      bytes({0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n', 0x01, 9, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 'x'});
  EXPECT_EQ(dut.out(), expected);
  EXPECT_EQ(dut.size(), expected.size());
}

TEST(McapWriter, SchemaAndChannelRecordsLaidOutByHand) {
  Writer dut("", "");
  dut.out().clear();
  EXPECT_EQ(dut.add_schema("s", "jsonschema", "{}"), 1);
  // opcode 0x03, length 2 + (4+1) + (4+10) + (4+2) = 27; id 1; name; encoding; data (uint32-prefixed)
  EXPECT_EQ(dut.out(), bytes({0x03, 27, 0, 0, 0, 0, 0, 0, 0, 1, 0, 1, 0, 0, 0, 's', 10, 0, 0, 0}) + "jsonschema" +
                           bytes({2, 0, 0, 0}) + "{}");
  dut.out().clear();
  EXPECT_EQ(dut.add_channel(1, "/a", "json", {{"k", "v"}}), 0);
  // opcode 0x04, length 2 + 2 + (4+2) + (4+4) + (4 + (4+1) + (4+1)) = 32
  EXPECT_EQ(dut.out(), bytes({0x04, 32, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 2, 0, 0, 0, '/', 'a', 4, 0, 0, 0}) + "json" +
                           bytes({10, 0, 0, 0, 1, 0, 0, 0, 'k', 1, 0, 0, 0, 'v'}));
}

TEST(McapWriter, AChunkHoldsTheMessagesWithTheirCrcAndIsFollowedByItsMessageIndex) {
  Writer dut("", "");
  dut.add_schema("s", "jsonschema", "{}");
  dut.add_channel(1, "/a", "json");
  dut.out().clear();
  const std::uint64_t chunk_at = dut.size();
  dut.add_message(0, 1000, 1001, "{}");
  dut.add_message(0, 2000, 2001, "[1]");
  EXPECT_TRUE(dut.out().empty());  // nothing leaves before the chunk is whole
  dut.end_chunk();
  // The chunk's records, by hand: Message = opcode 0x05, length 22 + data, channel u16, sequence
  // u32 (0, 1), log_time, publish_time, data.
  const std::string m1 = bytes({0x05}) + le(24, 8) + le(0, 2) + le(0, 4) + le(1000, 8) + le(1001, 8) + "{}";
  const std::string m2 = bytes({0x05}) + le(25, 8) + le(0, 2) + le(1, 4) + le(2000, 8) + le(2001, 8) + "[1]";
  ASSERT_EQ(m1.size(), 33u);
  const std::string records = m1 + m2;
  const std::string& out = dut.out();
  ASSERT_GE(out.size(), 9u + 8 + 8 + 8 + 4 + 4 + 8 + records.size());
  EXPECT_EQ(out[0], 0x06);
  const std::uint64_t length = u64_at(out, 1);
  EXPECT_EQ(length, 8 + 8 + 8 + 4 + 4 + 8 + records.size());  // the chunk's content length
  EXPECT_EQ(u64_at(out, 9), 1000u);                           // message_start_time
  EXPECT_EQ(u64_at(out, 17), 2000u);                          // message_end_time
  EXPECT_EQ(u64_at(out, 25), records.size());                 // uncompressed_size
  EXPECT_EQ(u32_at(out, 33), crc32(records.data(), records.size()));
  EXPECT_EQ(u32_at(out, 37), 0u);              // compression "" (uint32 0)
  EXPECT_EQ(u64_at(out, 41), records.size());  // records: uint64 length prefix
  EXPECT_EQ(out.substr(49, records.size()), records);
  // Then one Message Index for channel 0: opcode 0x07, length 2 + 4 + 2 × 16 = 38, entries (time,
  // offset of the message within the chunk's records: 0 and 33).
  const std::string index = out.substr(9 + length);
  EXPECT_EQ(index, bytes({0x07, 38, 0, 0, 0, 0, 0, 0,    0,    0, 0, 32, 0, 0, 0, 0xE8, 0x03, 0, 0, 0, 0, 0, 0, 0,
                          0,    0,  0, 0, 0, 0, 0, 0xD0, 0x07, 0, 0, 0,  0, 0, 0, 33,   0,    0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(dut.size(), chunk_at + out.size());
}

TEST(McapWriter, TheSummaryFooterAndCrcsPointWhereTheSpecSays) {
  Writer dut("", "t");
  dut.add_schema("s", "jsonschema", "{}");
  dut.add_channel(1, "/a", "json");
  dut.add_message(0, 5, 5, "1");
  dut.end_chunk();
  dut.add_message(0, 7, 7, "2");
  dut.finish();
  const std::string file = dut.out();
  ASSERT_EQ(file.size(), dut.size());
  EXPECT_EQ(file.substr(file.size() - 8), file.substr(0, 8));  // the trailing magic
  const std::size_t footer = file.size() - 8 - 29;
  EXPECT_EQ(file[footer], 0x02);
  EXPECT_EQ(u64_at(file, footer + 1), 20u);
  const std::uint64_t summary_start = u64_at(file, footer + 9);
  const std::uint64_t summary_offset_start = u64_at(file, footer + 17);
  // Data End right before the summary: opcode 0x0F, length 4, the CRC of every byte before it.
  const std::size_t data_end = summary_start - 13;
  EXPECT_EQ(file[data_end], 0x0F);
  EXPECT_EQ(u64_at(file, data_end + 1), 4u);
  EXPECT_EQ(u32_at(file, data_end + 9), crc32(file.data(), data_end));
  // The summary starts with the schema, the offsets section with Summary Offset records; the
  // footer's CRC covers [summary_start, the CRC field).
  EXPECT_EQ(file[summary_start], 0x03);
  EXPECT_EQ(file[summary_offset_start], 0x0E);
  EXPECT_EQ(u32_at(file, footer + 25), crc32(file.data() + summary_start, footer + 25 - summary_start));
  // Four groups (schemas, channels, statistics, chunk indexes), each record 1 + 8 + 17 bytes.
  EXPECT_EQ(footer - summary_offset_start, 4u * 26u);
  // The statistics: 2 messages, 1 schema, 1 channel, 0, 0, 2 chunks, times 5..7.
  std::size_t stats = 0;
  for (std::size_t g = 0; g < 4; ++g) {
    const std::size_t at = summary_offset_start + 26 * g;
    if (file[at + 9] == 0x0B) stats = u64_at(file, at + 10);
  }
  ASSERT_NE(stats, 0u);
  EXPECT_EQ(file[stats], 0x0B);
  EXPECT_EQ(u64_at(file, stats + 9), 2u);
  EXPECT_EQ(file[stats + 17], 1);            // schema_count u16
  EXPECT_EQ(u32_at(file, stats + 19), 1u);   // channel_count
  EXPECT_EQ(u32_at(file, stats + 31), 2u);   // chunk_count
  EXPECT_EQ(u64_at(file, stats + 35), 5u);   // message_start_time
  EXPECT_EQ(u64_at(file, stats + 43), 7u);   // message_end_time
  EXPECT_EQ(u32_at(file, stats + 51), 10u);  // channel_message_counts: one (u16, u64) entry
  EXPECT_EQ(u64_at(file, stats + 57), 2u);
}

TEST(McapReader, ReadsBackWhatWasWrittenAndRefusesForeignFiles) {
  Writer w("", "t");
  const auto schema = w.add_schema("s", "jsonschema", "{}");
  const auto a = w.add_channel(schema, "/a", "json"), b = w.add_channel(schema, "/b", "json");
  for (int k = 0; k < 10; ++k) {
    w.add_message(a, static_cast<std::uint64_t>(k), 0, "a" + std::to_string(k));
    w.add_message(b, static_cast<std::uint64_t>(k), 0, "b" + std::to_string(k));
    if (k % 3 == 2) w.end_chunk();
  }
  w.finish();
  const McapContents all = parse_mcap(w.out(), "f");
  EXPECT_TRUE(all.complete);
  ASSERT_EQ(all.messages.size(), 20u);
  EXPECT_EQ(all.messages[19].data, "b9");
  EXPECT_EQ(all.messages[19].sequence, 9u);
  ReadOptions only_b;
  only_b.topic = "/b";
  EXPECT_EQ(parse_mcap(w.out(), "f", only_b).messages.size(), 10u);

  EXPECT_THROW(parse_mcap("t,f_x\n0,1\n", "x.csv"), McapError);
  std::string flipped = w.out();
  // Byte 204: the first message's data (magic 8, header 18, schema 36, two channels 2 × 31, the
  // chunk's 49 bytes before its records, the message's 31 bytes before its data).
  ASSERT_EQ(flipped.substr(204, 2), "a0");
  flipped[204] = '!';
  try {
    parse_mcap(flipped, "f");
    ADD_FAILURE() << "a corrupted chunk was read";
  } catch (const McapError& e) {
    EXPECT_NE(std::string(e.what()).find("CRC"), std::string::npos) << e.what();
  }
  try {
    parse_mcap(w.out().substr(0, w.out().size() / 2), "f");
    ADD_FAILURE() << "a file cut short was read as complete";
  } catch (const McapError& e) {
    EXPECT_NE(std::string(e.what()).find("incomplete"), std::string::npos) << e.what();
  }
}

TEST(McapReader, AFileCutShortIsRecoveredFromItsWholeChunks) {
  Writer w("", "t");
  const auto schema = w.add_schema("s", "jsonschema", "{}");
  const auto a = w.add_channel(schema, "/a", "json");
  std::string written;
  for (int k = 0; k < 9; ++k) {
    w.add_message(a, static_cast<std::uint64_t>(k), 0, "m" + std::to_string(k));
    if (k % 3 == 2) {
      w.end_chunk();
      written += w.out();
      w.out().clear();
    }
  }
  // A crash during the fourth chunk's write: three whole chunks, then half a record.
  const std::string path = temp_file("cut.mcap");
  std::ofstream(path, std::ios::binary) << written << bytes({0x06, 100, 0, 0});
  ASSERT_FALSE(mcap_has_footer(path));
  EXPECT_EQ(recover_mcap(path), 9u);
  EXPECT_TRUE(mcap_has_footer(path));
  const McapContents back = read_mcap(path);
  EXPECT_TRUE(back.complete);
  ASSERT_EQ(back.messages.size(), 9u);
  EXPECT_EQ(back.messages[8].data, "m8");
  std::filesystem::remove(path);
}

// Issue 26: a file recovered record by record, never read whole: a hole of zeros after the whole
// chunks (a sparse `truncate -s 1G`) ends the records at once, a chunk whose CRC does not match
// ends them there, and what came before is kept.
TEST(McapReader, RecoveryReadsRecordByRecordAndStopsAtAHoleOrABadChunk) {
  Writer w("", "t");
  const auto a = w.add_channel(w.add_schema("s", "jsonschema", "{}"), "/a", "json");
  std::string written;
  for (int k = 0; k < 6; ++k) {
    w.add_message(a, static_cast<std::uint64_t>(k), 0, "m" + std::to_string(k));
    if (k % 3 == 2) {
      w.end_chunk();
      written += w.out();
      w.out().clear();
    }
  }
  const std::string sparse = temp_file("sparse.mcap");
  std::ofstream(sparse, std::ios::binary) << written;
  ASSERT_EQ(::truncate(sparse.c_str(), std::int64_t{1} << 30), 0);  // 1 GiB, all but the start a hole
  EXPECT_EQ(recover_mcap(sparse), 6u);
  EXPECT_LT(std::filesystem::file_size(sparse), 4096u);
  EXPECT_TRUE(read_mcap(sparse).complete);
  // The second chunk's records altered (its CRC no longer matches): the first chunk's 3 are kept.
  const std::string bad = temp_file("bad-crc.mcap");
  std::string altered = written;
  altered[altered.rfind("m4") + 1] = '9';
  std::ofstream(bad, std::ios::binary) << altered;
  EXPECT_EQ(recover_mcap(bad), 3u);
  EXPECT_EQ(read_mcap(bad).messages.back().data, "m2");
  // A link in the file's place is not followed (the link is what would be replaced).
  const std::string link = temp_file("link.mcap");
  std::filesystem::create_symlink(bad, link);
  EXPECT_THROW(recover_mcap(link), McapError);
  EXPECT_FALSE(mcap_has_footer(link));
  std::filesystem::remove(link);
  std::filesystem::remove(sparse);
  std::filesystem::remove(bad);
}
