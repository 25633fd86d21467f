#include "storage/mcap.h"

#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <stdexcept>
#include <system_error>

#include "core/file_io.h"

namespace binpick::storage {
namespace {

constexpr std::string_view kMagic("\x89MCAP0\r\n", 8);

enum Op : uint8_t {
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

// --- writing -----------------------------------------------------------------------------

template <typename T>
void Put(std::string& out, T v) {
  for (size_t i = 0; i < sizeof(T); ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}
void PutString(std::string& out, std::string_view s) {
  Put<uint32_t>(out, static_cast<uint32_t>(s.size()));
  out.append(s);
}
void PutStringMap(std::string& out, const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    PutString(body, k);
    PutString(body, v);
  }
  PutString(out, body);
}
template <typename V>
void PutIdMap(std::string& out, const std::map<uint16_t, V>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    Put<uint16_t>(body, k);
    Put<V>(body, v);
  }
  PutString(out, body);
}
std::string Record(Op op, std::string_view content) {
  std::string r;
  r.push_back(static_cast<char>(op));
  Put<uint64_t>(r, content.size());
  r.append(content);
  return r;
}
std::string SchemaRecord(const McapSchema& s) {
  std::string c;
  Put<uint16_t>(c, s.id);
  PutString(c, s.name);
  PutString(c, s.encoding);
  PutString(c, s.data);
  return Record(kSchema, c);
}
std::string ChannelRecord(const McapChannel& ch) {
  std::string c;
  Put<uint16_t>(c, ch.id);
  Put<uint16_t>(c, ch.schema_id);
  PutString(c, ch.topic);
  PutString(c, ch.message_encoding);
  PutStringMap(c, ch.metadata);
  return Record(kChannel, c);
}

}  // namespace

uint32_t internal::McapCrc32(uint32_t crc, std::string_view bytes) {
  // zlib's crc32 is MCAP's CRC32 (IEEE 802.3, as the specification's implementations use)
  size_t done = 0;
  while (done < bytes.size()) {
    const size_t n = std::min<size_t>(bytes.size() - done, 1u << 30);
    crc = static_cast<uint32_t>(
        crc32(crc, reinterpret_cast<const Bytef*>(bytes.data() + done), static_cast<uInt>(n)));
    done += n;
  }
  return crc;
}

McapWriter::McapWriter(const std::filesystem::path& path, McapCompression compression,
                       size_t chunk_bytes)
    : path_(path),
      temp_(path.string() + ".partial-" + std::to_string(::getpid())),
      compression_(compression),
      chunk_bytes_(chunk_bytes) {
  if (chunk_bytes == 0) throw std::invalid_argument("MCAP chunk size must be positive, got 0");
  out_.open(temp_, std::ios::binary | std::ios::trunc);
  if (!out_) throw std::runtime_error("cannot write " + temp_.string());
  std::string header;
  PutString(header, "");  // profile: none of the well-known ones (the messages are JSON)
  PutString(header, "binpick");
  Emit(kMagic);
  Emit(Record(kHeader, header));
}

McapWriter::~McapWriter() {
  if (!closed_) {
    out_.close();
    std::error_code ec;
    std::filesystem::remove(temp_, ec);
  }
}

void McapWriter::Emit(std::string_view bytes) {
  out_.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  if (!out_) throw std::runtime_error("cannot write " + temp_.string() + " (disk full?)");
  data_crc_ = internal::McapCrc32(data_crc_, bytes);
  offset_ += bytes.size();
}

uint16_t McapWriter::AddSchema(const std::string& name, const std::string& encoding,
                               const std::string& data) {
  if (closed_) throw std::logic_error("McapWriter::AddSchema after Close");
  if (schemas_.size() >= 65535) throw std::invalid_argument("an MCAP file holds 65535 schemas");
  McapSchema s{static_cast<uint16_t>(schemas_.size() + 1), name, encoding, data};
  chunk_ += SchemaRecord(s);
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

uint16_t McapWriter::AddChannel(const std::string& topic, uint16_t schema_id,
                                const std::string& message_encoding,
                                const std::map<std::string, std::string>& metadata) {
  if (closed_) throw std::logic_error("McapWriter::AddChannel after Close");
  if (schema_id > schemas_.size())
    throw std::invalid_argument("no MCAP schema " + std::to_string(schema_id));
  for (const auto& c : channels_) {
    if (c.topic == topic) throw std::invalid_argument("MCAP topic " + topic + " exists already");
  }
  if (channels_.size() >= 65535) throw std::invalid_argument("an MCAP file holds 65535 channels");
  McapChannel ch{static_cast<uint16_t>(channels_.size()), schema_id, topic, message_encoding,
                 metadata};
  chunk_ += ChannelRecord(ch);
  channels_.push_back(std::move(ch));
  return channels_.back().id;
}

void McapWriter::Write(uint16_t channel_id, uint64_t log_time_ns, std::string_view data) {
  if (closed_) throw std::logic_error("McapWriter::Write after Close");
  if (channel_id >= channels_.size())
    throw std::invalid_argument("no MCAP channel " + std::to_string(channel_id));
  std::string c;
  Put<uint16_t>(c, channel_id);
  Put<uint32_t>(c, sequence_[channel_id]++);
  Put<uint64_t>(c, log_time_ns);
  Put<uint64_t>(c, log_time_ns);
  c.append(data);
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  chunk_ += Record(kMessage, c);
  chunk_start_ = chunk_has_messages_ ? std::min(chunk_start_, log_time_ns) : log_time_ns;
  chunk_end_ = chunk_has_messages_ ? std::max(chunk_end_, log_time_ns) : log_time_ns;
  chunk_has_messages_ = true;
  first_time_ = message_count_ ? std::min(first_time_, log_time_ns) : log_time_ns;
  last_time_ = message_count_ ? std::max(last_time_, log_time_ns) : log_time_ns;
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= chunk_bytes_) FlushChunk();
}

void McapWriter::FlushChunk() {
  if (chunk_.empty()) return;
  std::string records;
  std::string compression;
  if (compression_ == McapCompression::kZstd) {
    compression = "zstd";
    records.resize(ZSTD_compressBound(chunk_.size()));
    const size_t n = ZSTD_compress(records.data(), records.size(), chunk_.data(), chunk_.size(), 3);
    if (ZSTD_isError(n)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(n));
    records.resize(n);
  } else {
    records = chunk_;
  }
  std::string c;
  Put<uint64_t>(c, chunk_has_messages_ ? chunk_start_ : 0);
  Put<uint64_t>(c, chunk_has_messages_ ? chunk_end_ : 0);
  Put<uint64_t>(c, chunk_.size());
  Put<uint32_t>(c, internal::McapCrc32(0, chunk_));
  PutString(c, compression);
  Put<uint64_t>(c, records.size());
  c += records;
  ChunkIndex index;
  index.start = chunk_has_messages_ ? chunk_start_ : 0;
  index.end = chunk_has_messages_ ? chunk_end_ : 0;
  index.offset = offset_;
  index.compressed = records.size();
  index.uncompressed = chunk_.size();
  const std::string chunk_record = Record(kChunk, c);
  index.length = chunk_record.size();
  Emit(chunk_record);
  const uint64_t index_start = offset_;
  for (const auto& [channel, entries] : chunk_index_) {
    std::string m;
    Put<uint16_t>(m, channel);
    std::string body;
    for (const auto& [time, at] : entries) {
      Put<uint64_t>(body, time);
      Put<uint64_t>(body, at);
    }
    PutString(m, body);
    index.index_offsets[channel] = offset_;
    Emit(Record(kMessageIndex, m));
  }
  index.index_length = offset_ - index_start;
  chunk_indexes_.push_back(std::move(index));
  chunk_.clear();
  chunk_index_.clear();
  chunk_has_messages_ = false;
}

void McapWriter::Close() {
  if (closed_) return;
  FlushChunk();
  std::string end;
  Put<uint32_t>(end, data_crc_);
  Emit(Record(kDataEnd, end));
  // the summary, grouped by opcode, each group's place kept for the summary offsets
  const uint64_t summary_start = offset_;
  data_crc_ = 0;  // from here on: the summary's CRC
  std::vector<std::tuple<Op, uint64_t, uint64_t>> groups;
  auto group = [&](Op op, const std::vector<std::string>& records) {
    if (records.empty()) return;
    const uint64_t start = offset_;
    for (const auto& r : records) Emit(r);
    groups.emplace_back(op, start, offset_ - start);
  };
  std::vector<std::string> records;
  for (const auto& s : schemas_) records.push_back(SchemaRecord(s));
  group(kSchema, records);
  records.clear();
  for (const auto& ch : channels_) records.push_back(ChannelRecord(ch));
  group(kChannel, records);
  std::string stats;
  Put<uint64_t>(stats, message_count_);
  Put<uint16_t>(stats, static_cast<uint16_t>(schemas_.size()));
  Put<uint32_t>(stats, static_cast<uint32_t>(channels_.size()));
  Put<uint32_t>(stats, 0);  // attachments
  Put<uint32_t>(stats, 0);  // metadata
  Put<uint32_t>(stats, static_cast<uint32_t>(chunk_indexes_.size()));
  Put<uint64_t>(stats, first_time_);
  Put<uint64_t>(stats, last_time_);
  PutIdMap(stats, channel_counts_);
  group(kStatistics, {Record(kStatistics, stats)});
  records.clear();
  for (const auto& ci : chunk_indexes_) {
    std::string c;
    Put<uint64_t>(c, ci.start);
    Put<uint64_t>(c, ci.end);
    Put<uint64_t>(c, ci.offset);
    Put<uint64_t>(c, ci.length);
    PutIdMap(c, ci.index_offsets);
    Put<uint64_t>(c, ci.index_length);
    PutString(c, compression_ == McapCompression::kZstd ? "zstd" : "");
    Put<uint64_t>(c, ci.compressed);
    Put<uint64_t>(c, ci.uncompressed);
    records.push_back(Record(kChunkIndex, c));
  }
  group(kChunkIndex, records);
  const uint64_t summary_offset_start = offset_;
  for (const auto& [op, start, length] : groups) {
    std::string c;
    c.push_back(static_cast<char>(op));
    Put<uint64_t>(c, start);
    Put<uint64_t>(c, length);
    Emit(Record(kSummaryOffset, c));
  }
  // the footer's CRC covers the summary up to and including its own summary_offset_start
  std::string footer_head;
  footer_head.push_back(static_cast<char>(kFooter));
  Put<uint64_t>(footer_head, 8 + 8 + 4);
  Put<uint64_t>(footer_head, summary_start);
  Put<uint64_t>(footer_head, summary_offset_start);
  const uint32_t summary_crc = internal::McapCrc32(data_crc_, footer_head);
  Put<uint32_t>(footer_head, summary_crc);
  Emit(footer_head);
  Emit(kMagic);
  out_.close();
  if (!out_) throw std::runtime_error("cannot write " + temp_.string());
  std::error_code ec;
  std::filesystem::rename(temp_, path_, ec);
  if (ec) {
    std::filesystem::remove(temp_, ec);
    throw std::runtime_error("cannot write " + path_.string() + ": " + ec.message());
  }
  closed_ = true;
}

}  // namespace binpick::storage
