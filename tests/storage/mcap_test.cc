// The MCAP writer and reader against each other and against the specification's layout: every
// message back bit for bit over several chunks, both compressions; the footer, summary offsets
// and CRCs where the specification puts them; every damaged or truncated file refused.
#include "storage/mcap.h"

#include <cstring>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "tests/test_dir.h"

namespace binpick::storage {
namespace {

std::vector<uint8_t> ReadAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

uint64_t U64(const std::vector<uint8_t>& b, size_t at) {
  uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | b[at + static_cast<size_t>(i)];
  return v;
}

// Writes 300 messages on three channels (two sharing a schema), `chunk` bytes a chunk.
std::vector<McapMessage> WriteSample(const std::filesystem::path& path, McapCompression c,
                                     size_t chunk) {
  McapWriter w(path, c, chunk);
  const uint16_t json = w.AddSchema("binpick.Sample", "jsonschema", R"({"type":"object"})");
  const uint16_t a = w.AddChannel("/a", json, "json", {{"note", "first"}});
  const uint16_t b = w.AddChannel("/b", json, "json");
  const uint16_t raw = w.AddChannel("/raw", 0, "application/octet-stream");
  std::vector<McapMessage> sent;
  std::mt19937 rng(7);
  uint32_t seq[3] = {0, 0, 0};
  for (int i = 0; i < 300; ++i) {
    const uint16_t ch = i % 3 == 0 ? a : i % 3 == 1 ? b : raw;
    std::string data;
    if (ch == raw) {
      data.resize(200 + rng() % 500);
      for (char& x : data) x = static_cast<char>(rng());
    } else {
      data = R"({"i":)" + std::to_string(i) + "}";
    }
    const uint64_t t = 1'000'000'000ull * 1700000000 + 1000ull * static_cast<uint64_t>(i);
    w.Write(ch, t, data);
    sent.push_back({ch, seq[ch]++, t, t, data});
  }
  EXPECT_EQ(w.messages(), 300u);
  w.Close();
  return sent;
}

TEST(McapTest, EveryMessageComesBackOverManyChunksWithEitherCompression) {
  binpick::testing::TestDir dir("binpick_mcap_");
  for (McapCompression c : {McapCompression::kZstd, McapCompression::kNone}) {
    const auto path = dir.path() / "sample.mcap";
    const auto sent = WriteSample(path, c, 4096);
    const auto read = ReadMcapFile(path);
    ASSERT_TRUE(read) << read.error();
    const McapFile& f = read.value();
    EXPECT_EQ(f.library, "binpick");
    EXPECT_EQ(f.messages, sent);
    EXPECT_GT(f.chunks, 5);  // about 65 kB of messages in 4 kB chunks
    EXPECT_EQ(f.chunk_indexes, f.chunks);
    ASSERT_EQ(f.schemas.size(), 1u);
    EXPECT_EQ(f.schemas[0].name, "binpick.Sample");
    ASSERT_EQ(f.channels.size(), 3u);
    ASSERT_NE(f.Channel("/a"), nullptr);
    EXPECT_EQ(f.Channel("/a")->metadata.at("note"), "first");
    EXPECT_EQ(f.Channel("/raw")->schema_id, 0);
    EXPECT_EQ(f.MessagesOn("/b").size(), 100u);
    ASSERT_TRUE(f.statistics);
    EXPECT_EQ(f.statistics->message_count, 300u);
    EXPECT_EQ(f.statistics->channel_message_counts.at(f.Channel("/raw")->id), 100u);
    EXPECT_EQ(f.statistics->message_start_time, sent.front().log_time);
    EXPECT_EQ(f.statistics->message_end_time, sent.back().log_time);
  }
}

TEST(McapTest, TheFileIsLaidOutAsTheSpecificationSays) {
  binpick::testing::TestDir dir("binpick_mcap_");
  const auto path = dir.path() / "sample.mcap";
  WriteSample(path, McapCompression::kZstd, 1 << 20);
  const auto b = ReadAll(path);
  const std::string magic("\x89MCAP0\r\n", 8);
  ASSERT_GT(b.size(), 64u);
  EXPECT_EQ(std::string(b.begin(), b.begin() + 8), magic);
  EXPECT_EQ(std::string(b.end() - 8, b.end()), magic);
  EXPECT_EQ(b[8], 0x01);  // the header record first
  // the footer: opcode, length 20, summary start, summary offset start, CRC, then the magic
  const size_t footer = b.size() - 8 - (1 + 8 + 20);
  EXPECT_EQ(b[footer], 0x02);
  EXPECT_EQ(U64(b, footer + 1), 20u);
  const uint64_t summary = U64(b, footer + 9), offsets = U64(b, footer + 17);
  ASSERT_LT(summary, offsets);
  ASSERT_LT(offsets, footer);
  EXPECT_EQ(b[summary - (1 + 8 + 4)], 0x0F);  // the data end right before the summary
  // the summary offsets: one a group (schema, channel, statistics, chunk index), each
  // pointing at a record of its opcode
  std::vector<uint8_t> groups;
  for (size_t at = offsets; at < footer; at += 1 + 8 + 17) {
    ASSERT_EQ(b[at], 0x0E);
    const uint8_t op = b[at + 9];
    groups.push_back(op);
    EXPECT_EQ(b[U64(b, at + 10)], op);
  }
  EXPECT_EQ(groups, (std::vector<uint8_t>{0x03, 0x04, 0x0B, 0x08}));
}

TEST(McapTest, DamagedAndTruncatedFilesAreRefusedWithTheirPlace) {
  binpick::testing::TestDir dir("binpick_mcap_");
  const auto path = dir.path() / "sample.mcap";
  WriteSample(path, McapCompression::kNone, 4096);
  const auto good = ReadAll(path);
  ASSERT_TRUE(ReadMcap(good));
  // every truncation: an error value, never a crash
  for (size_t n = 0; n < good.size(); n += 97) {
    const std::vector<uint8_t> cut(good.begin(), good.begin() + static_cast<long>(n));
    EXPECT_FALSE(ReadMcap(cut)) << n;
  }
  // a flipped byte in a message's data: the chunk's CRC catches it
  auto flipped = good;
  const std::string needle = R"({"i":150})";
  const auto at = std::search(flipped.begin(), flipped.end(), needle.begin(), needle.end());
  ASSERT_NE(at, flipped.end());
  *(at + 5) ^= 0x01;
  const auto r = ReadMcap(flipped);
  ASSERT_FALSE(r);
  EXPECT_NE(r.error().find("chunk CRC does not match"), std::string::npos) << r.error();
  EXPECT_NE(r.error().find("at byte"), std::string::npos) << r.error();
  // random damage anywhere: an error value or, where the damage is in a field no CRC covers
  // (a time, an index offset), a file that still reads
  std::mt19937 rng(11);
  int refused = 0;
  for (int k = 0; k < 2000; ++k) {
    auto d = good;
    for (int j = 0; j < 3; ++j) d[rng() % d.size()] = static_cast<uint8_t>(rng());
    const auto result = ReadMcap(d);
    if (result) {
      EXPECT_EQ(result.value().messages.size(), 300u);
    } else {
      ++refused;
    }
  }
  EXPECT_GT(refused, 1900);  // almost every byte is under a CRC or a length
  const std::vector<uint8_t> not_mcap = {'P', 'K', 3, 4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0};
  EXPECT_NE(ReadMcap(not_mcap).error().find("not an MCAP file"), std::string::npos);
}

TEST(McapTest, AChunkThatClaimsMoreThanItHoldsIsRefusedWithoutMakingRoomForIt) {
  binpick::testing::TestDir dir("binpick_mcap_");
  const auto path = dir.path() / "sample.mcap";
  WriteSample(path, McapCompression::kZstd, 1 << 20);
  const auto good = ReadAll(path);
  const size_t header = 8 + 1 + 8 + U64(good, 9);  // magic, then the header record
  ASSERT_EQ(good[header], 0x06);                   // the first chunk
  const size_t size_at = header + 1 + 8 + 16;      // its uncompressed_size
  const uint64_t real = U64(good, size_at);
  auto claim = [&](uint64_t n) {
    auto b = good;
    for (int i = 0; i < 8; ++i)
      b[size_at + static_cast<size_t>(i)] = static_cast<uint8_t>(n >> (8 * i));
    return ReadMcap(b);
  };
  // 1 GiB claimed for a few kB: decompressed as far as the frames go, then refused
  const auto big = claim(1ull << 30);
  ASSERT_FALSE(big);
  EXPECT_NE(big.error().find("decompresses to"), std::string::npos) << big.error();
  const auto huge = claim(1ull << 40);
  ASSERT_FALSE(huge);
  EXPECT_NE(huge.error().find("at most"), std::string::npos) << huge.error();
  const auto less = claim(real - 1);
  ASSERT_FALSE(less);
  EXPECT_NE(less.error().find("chunk"), std::string::npos) << less.error();
  EXPECT_TRUE(claim(real));
}

TEST(McapTest, AWriterThatFailsOrIsNotClosedLeavesNothing) {
  binpick::testing::TestDir dir("binpick_mcap_");
  const auto path = dir.path() / "kept.mcap";
  WriteSample(path, McapCompression::kZstd, 4096);
  const auto before = ReadAll(path);
  {
    McapWriter w(path, McapCompression::kZstd);
    const uint16_t ch = w.AddChannel("/x", 0, "json");
    w.Write(ch, 1, "{}");
    EXPECT_THROW(w.Write(7, 1, "{}"), std::invalid_argument);
    EXPECT_THROW(w.AddChannel("/x", 0, "json"), std::invalid_argument);
    EXPECT_THROW(w.AddChannel("/y", 3, "json"), std::invalid_argument);
  }  // destroyed unclosed: the earlier file stays, no temporary is left
  EXPECT_EQ(ReadAll(path), before);
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir.path()))
    files += e.is_regular_file();
  EXPECT_EQ(files, 1);
  EXPECT_THROW(McapWriter(dir.path() / "no-such-dir" / "x.mcap", McapCompression::kNone),
               std::runtime_error);
}

}  // namespace
}  // namespace binpick::storage
