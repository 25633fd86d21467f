// ReadMcap: every record of an MCAP file checked against the specification as it is parsed.
#include <zstd.h>

#include <algorithm>
#include <memory>
#include <stdexcept>

#include "core/file_io.h"
#include "storage/mcap.h"

namespace binpick::storage {
namespace {

constexpr std::string_view kMagic("\x89MCAP0\r\n", 8);

// A parse failure: its message names the byte offset; ReadMcap turns it into an error value.
struct Malformed : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Reads fields of one record (or of the file) within [begin, end), `base` the offset of
// `begin` in the file, for messages.
class Cursor {
 public:
  Cursor(std::string_view bytes, uint64_t base) : bytes_(bytes), base_(base) {}
  size_t left() const { return bytes_.size() - at_; }
  uint64_t offset() const { return base_ + at_; }
  bool done() const { return at_ == bytes_.size(); }
  [[noreturn]] void Fail(const std::string& what) const {
    throw Malformed("MCAP: " + what + " at byte " + std::to_string(offset()));
  }
  template <typename T>
  T Get(const char* what) {
    if (left() < sizeof(T)) Fail(std::string("truncated ") + what);
    T v = 0;
    for (size_t i = 0; i < sizeof(T); ++i)
      v |= static_cast<T>(static_cast<T>(static_cast<uint8_t>(bytes_[at_ + i])) << (8 * i));
    at_ += sizeof(T);
    return v;
  }
  std::string_view Take(uint64_t n, const char* what) {
    if (left() < n)
      Fail(std::string(what) + " of " + std::to_string(n) + " bytes overruns its record");
    const auto s = bytes_.substr(at_, n);
    at_ += n;
    return s;
  }
  std::string String(const char* what) { return std::string(Take(Get<uint32_t>(what), what)); }
  std::map<std::string, std::string> StringMap(const char* what) {
    Cursor body(Take(Get<uint32_t>(what), what), offset());
    std::map<std::string, std::string> m;
    while (!body.done()) {
      std::string k = body.String(what);
      m[k] = body.String(what);
    }
    return m;
  }
  template <typename V>
  std::map<uint16_t, V> IdMap(const char* what) {
    Cursor body(Take(Get<uint32_t>(what), what), offset());
    std::map<uint16_t, V> m;
    while (!body.done()) {
      const auto k = body.Get<uint16_t>(what);
      m[k] = body.Get<V>(what);
    }
    return m;
  }
  // one record: its opcode and a cursor over its content
  std::pair<uint8_t, Cursor> Next() {
    const uint64_t start = offset();
    const auto op = Get<uint8_t>("record opcode");
    const auto length = Get<uint64_t>("record length");
    if (length > left()) {
      throw Malformed("MCAP: record 0x" + Hex(op) + " of " + std::to_string(length) +
                      " bytes at byte " + std::to_string(start) + " overruns the file");
    }
    const uint64_t content_at = offset();
    return {op, Cursor(Take(length, "record"), content_at)};
  }
  static std::string Hex(uint8_t op) {
    const char* digits = "0123456789abcdef";
    return {digits[op >> 4], digits[op & 15]};
  }

 private:
  std::string_view bytes_;
  uint64_t base_;
  size_t at_ = 0;
};

uint32_t Crc(std::string_view bytes) { return internal::McapCrc32(0, bytes); }

// The largest chunk read (uncompressed): writers make chunks of about 1-4 MB.
constexpr uint64_t kMaxChunk = 1ull << 30;

// Decompresses zstd `in` into `out`, at most `limit` bytes, growing `out` only as the frames
// produce bytes (never to a size the input merely claims); an error message, or empty.
std::string Decompress(std::string_view in, uint64_t limit, std::string& out) {
  std::unique_ptr<ZSTD_DCtx, size_t (*)(ZSTD_DCtx*)> ctx(ZSTD_createDCtx(), ZSTD_freeDCtx);
  if (!ctx) return "no memory for a zstd context";
  ZSTD_inBuffer src{in.data(), in.size(), 0};
  out.clear();
  size_t last = 1;  // ZSTD_decompressStream's hint: 0 once a frame is complete
  while (src.pos < src.size) {
    const size_t have = out.size();
    size_t room =
        static_cast<size_t>(std::min<uint64_t>(limit - have, std::max<size_t>(have, 1 << 16)));
    if (room == 0) room = 1;  // one byte more than allowed shows the frames go on
    out.resize(have + room);
    ZSTD_outBuffer dst{out.data(), out.size(), have};
    const size_t before = src.pos;
    last = ZSTD_decompressStream(ctx.get(), &dst, &src);
    out.resize(dst.pos);
    if (ZSTD_isError(last)) return ZSTD_getErrorName(last);
    if (out.size() > limit) return "more than the " + std::to_string(limit) + " bytes it claims";
    if (src.pos == before && dst.pos == have) return "no progress";
  }
  if (last != 0) return "its last frame is truncated";
  return "";
}

class Parser {
 public:
  explicit Parser(McapFile& file) : f_(file) {}

  void AddSchema(Cursor& c) {
    McapSchema s;
    s.id = c.Get<uint16_t>("schema id");
    s.name = c.String("schema name");
    s.encoding = c.String("schema encoding");
    s.data = c.String("schema data");
    if (s.id == 0) return;  // invalid: ignored, as the specification says
    if (const auto* known = f_.Schema(s.id)) {
      if (!(*known == s))
        c.Fail("schema " + std::to_string(s.id) + " differs from its first record");
      return;
    }
    f_.schemas.push_back(std::move(s));
  }
  void AddChannel(Cursor& c) {
    McapChannel ch;
    ch.id = c.Get<uint16_t>("channel id");
    ch.schema_id = c.Get<uint16_t>("channel schema id");
    ch.topic = c.String("channel topic");
    ch.message_encoding = c.String("channel message encoding");
    ch.metadata = c.StringMap("channel metadata");
    if (ch.schema_id != 0 && !f_.Schema(ch.schema_id)) {
      c.Fail("channel " + std::to_string(ch.id) + " of unknown schema " +
             std::to_string(ch.schema_id));
    }
    for (const auto& known : f_.channels) {
      if (known.id != ch.id) continue;
      if (!(known == ch))
        c.Fail("channel " + std::to_string(ch.id) + " differs from its first record");
      return;
    }
    f_.channels.push_back(std::move(ch));
  }
  void AddMessage(Cursor& c) {
    McapMessage m;
    m.channel_id = c.Get<uint16_t>("message channel id");
    m.sequence = c.Get<uint32_t>("message sequence");
    m.log_time = c.Get<uint64_t>("message log time");
    m.publish_time = c.Get<uint64_t>("message publish time");
    m.data = std::string(c.Take(c.left(), "message data"));
    const bool known = std::any_of(f_.channels.begin(), f_.channels.end(),
                                   [&](const McapChannel& ch) { return ch.id == m.channel_id; });
    if (!known) c.Fail("message on unknown channel " + std::to_string(m.channel_id));
    f_.messages.push_back(std::move(m));
  }
  void Chunk(Cursor& c) {
    c.Get<uint64_t>("chunk start time");
    c.Get<uint64_t>("chunk end time");
    const auto size = c.Get<uint64_t>("chunk uncompressed size");
    const auto crc = c.Get<uint32_t>("chunk CRC");
    const std::string compression = c.String("chunk compression");
    const auto records_size = c.Get<uint64_t>("chunk records length");
    const uint64_t records_at = c.offset();
    const auto records = c.Take(records_size, "chunk records");
    std::string plain;
    if (compression == "zstd") {
      if (size > kMaxChunk) {
        c.Fail("chunk claims " + std::to_string(size) + " uncompressed bytes (at most " +
               std::to_string(kMaxChunk) + " are read)");
      }
      const auto framed = ZSTD_getFrameContentSize(records.data(), records.size());
      if (framed == ZSTD_CONTENTSIZE_ERROR) c.Fail("chunk records are not a zstd frame");
      if (framed != ZSTD_CONTENTSIZE_UNKNOWN && framed > size) {
        c.Fail("chunk claims " + std::to_string(size) + " uncompressed bytes, its frame " +
               std::to_string(framed));
      }
      const auto n = Decompress(records, size, plain);
      if (!n.empty()) c.Fail("chunk does not decompress: " + n);
      if (plain.size() != size)
        c.Fail("chunk decompresses to " + std::to_string(plain.size()) + " bytes, not " +
               std::to_string(size));
    } else if (compression.empty()) {
      if (size != records.size())
        c.Fail("uncompressed chunk of " + std::to_string(records.size()) + " bytes claims " +
               std::to_string(size));
      plain = std::string(records);
    } else {
      c.Fail("chunk compression '" + compression + "' is not supported (zstd or none)");
    }
    if (crc != 0 && Crc(plain) != crc) c.Fail("chunk CRC does not match its records");
    ++f_.chunks;
    // offsets inside a chunk are of its uncompressed records; errors name the chunk's bytes
    Cursor inner(plain, records_at);
    while (!inner.done()) {
      auto [op, rc] = inner.Next();
      switch (op) {
        case 0x03:
          AddSchema(rc);
          break;
        case 0x04:
          AddChannel(rc);
          break;
        case 0x05:
          AddMessage(rc);
          break;
        default:
          break;  // other and private records: ignored
      }
    }
  }
  McapStatistics Statistics(Cursor& c) {
    McapStatistics s;
    s.message_count = c.Get<uint64_t>("statistics message count");
    s.schema_count = c.Get<uint16_t>("statistics schema count");
    s.channel_count = c.Get<uint32_t>("statistics channel count");
    s.attachment_count = c.Get<uint32_t>("statistics attachment count");
    s.metadata_count = c.Get<uint32_t>("statistics metadata count");
    s.chunk_count = c.Get<uint32_t>("statistics chunk count");
    s.message_start_time = c.Get<uint64_t>("statistics start time");
    s.message_end_time = c.Get<uint64_t>("statistics end time");
    s.channel_message_counts = c.IdMap<uint64_t>("statistics channel counts");
    return s;
  }

 private:
  McapFile& f_;
};

McapFile Parse(std::string_view bytes) {
  if (bytes.size() < 2 * kMagic.size() || bytes.substr(0, kMagic.size()) != kMagic)
    throw Malformed("MCAP: not an MCAP file (no leading magic)");
  if (bytes.substr(bytes.size() - kMagic.size()) != kMagic)
    throw Malformed("MCAP: truncated (no trailing magic)");
  McapFile f;
  Parser p(f);
  Cursor file(bytes.substr(0, bytes.size() - kMagic.size()), 0);
  file.Take(kMagic.size(), "magic");
  {
    auto [op, c] = file.Next();
    if (op != 0x01) c.Fail("the first record is 0x" + Cursor::Hex(op) + ", not a header");
    f.profile = c.String("header profile");
    f.library = c.String("header library");
  }
  bool footer = false, data_end = false, summary = false;
  uint64_t summary_start_seen = 0;
  while (!file.done()) {
    const uint64_t record_at = file.offset();
    auto [op, c] = file.Next();
    if (footer) c.Fail("a record after the footer");
    switch (op) {
      case 0x01:
        c.Fail("a second header");
      case 0x02: {
        const auto summary_start = c.Get<uint64_t>("footer summary start");
        c.Get<uint64_t>("footer summary offset start");
        const auto crc = c.Get<uint32_t>("footer summary CRC");
        if (summary_start != 0 && summary_start != summary_start_seen)
          c.Fail("footer's summary start " + std::to_string(summary_start) +
                 " is not where the summary begins");
        if (crc != 0 && summary_start != 0) {
          const auto covered = bytes.substr(summary_start, record_at + 1 + 8 + 16 - summary_start);
          if (Crc(covered) != crc) c.Fail("summary CRC does not match");
        }
        footer = true;
        break;
      }
      case 0x03:
        p.AddSchema(c);
        break;
      case 0x04:
        p.AddChannel(c);
        break;
      case 0x05:
        if (data_end) c.Fail("a message after the data end");
        p.AddMessage(c);
        break;
      case 0x06:
        p.Chunk(c);
        break;
      case 0x08:
        ++f.chunk_indexes;
        break;
      case 0x09:
        ++f.attachments;
        break;
      case 0x0B: {
        if (f.statistics) c.Fail("a second statistics record");
        f.statistics = p.Statistics(c);
        break;
      }
      case 0x0C: {
        std::string name = c.String("metadata name");
        f.metadata.emplace_back(std::move(name), c.StringMap("metadata"));
        break;
      }
      case 0x0F: {
        const auto crc = c.Get<uint32_t>("data end CRC");
        if (crc != 0 && Crc(bytes.substr(0, record_at)) != crc)
          c.Fail("data section CRC does not match");
        data_end = true;
        break;
      }
      default:
        break;  // indexes, summary offsets and private records
    }
    if (data_end && !summary && op != 0x0F) {
      summary = true;
      summary_start_seen = record_at;
    }
  }
  if (!footer) throw Malformed("MCAP: truncated (no footer)");
  if (const auto& s = f.statistics) {
    if (s->message_count != f.messages.size()) {
      throw Malformed("MCAP: statistics count " + std::to_string(s->message_count) +
                      " messages, the file holds " + std::to_string(f.messages.size()));
    }
    if (s->chunk_count != static_cast<uint32_t>(f.chunks)) {
      throw Malformed("MCAP: statistics count " + std::to_string(s->chunk_count) +
                      " chunks, the file holds " + std::to_string(f.chunks));
    }
  }
  return f;
}

}  // namespace

const McapChannel* McapFile::Channel(std::string_view topic) const {
  for (const auto& c : channels) {
    if (c.topic == topic) return &c;
  }
  return nullptr;
}
const McapSchema* McapFile::Schema(uint16_t id) const {
  for (const auto& s : schemas) {
    if (s.id == id) return &s;
  }
  return nullptr;
}
std::vector<const McapMessage*> McapFile::MessagesOn(std::string_view topic) const {
  std::vector<const McapMessage*> out;
  const McapChannel* c = Channel(topic);
  if (!c) return out;
  for (const auto& m : messages) {
    if (m.channel_id == c->id) out.push_back(&m);
  }
  return out;
}

core::Result<McapFile> ReadMcap(std::span<const uint8_t> bytes) {
  try {
    return core::Result<McapFile>::Ok(
        Parse(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size())));
  } catch (const Malformed& e) {
    return core::Result<McapFile>::Error(e.what());
  }
}

core::Result<McapFile> ReadMcapFile(const std::filesystem::path& path) {
  auto bytes = core::ReadBinaryFile(path);
  if (!bytes) return core::Result<McapFile>::Error(bytes.error());
  auto f = ReadMcap(bytes.value());
  if (!f) return core::Result<McapFile>::Error(path.string() + ": " + f.error());
  return f;
}

}  // namespace binpick::storage
