#pragma once
/// @file
/// MCAP files (https://mcap.dev/spec, major version 0), written and read from the
/// specification: the container Foxglove, rerun and ROS 2 bags (rosbag2's default storage)
/// read. The writer puts messages in chunks (zstd or uncompressed) with their message indexes,
/// and ends the file with a summary (schemas, channels, statistics, chunk indexes, summary
/// offsets) and the CRCs of the data and summary sections. The reader takes any conforming file
/// (indexed or not, chunked or not; zstd or uncompressed chunks) and checks every CRC it finds.
/// No zstd type appears here.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/result.h"

namespace binpick::storage {

/// How the writer compresses its chunks.
enum class McapCompression { kNone, kZstd };

/// A schema record: how the messages of the channels that refer to it are laid out.
struct McapSchema {
  uint16_t id = 0;       ///< 1 … 65535 (0 means "no schema" in a channel)
  std::string name;      ///< e.g. "foxglove.PointCloud", "sensor_msgs/msg/Image"
  std::string encoding;  ///< e.g. "jsonschema", "ros2msg"; empty: no schema data
  std::string data;
  bool operator==(const McapSchema&) const = default;
};

/// A channel record: a topic's stream of messages.
struct McapChannel {
  uint16_t id = 0;
  uint16_t schema_id = 0;        ///< 0: no schema
  std::string topic;             ///< e.g. "/camera/depth"
  std::string message_encoding;  ///< e.g. "json", "cdr"
  std::map<std::string, std::string> metadata;
  bool operator==(const McapChannel&) const = default;
};

/// A message record. Times are nanoseconds since the Unix epoch.
struct McapMessage {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0;
  uint64_t publish_time = 0;
  std::string data;
  bool operator==(const McapMessage&) const = default;
};

/// Writes an MCAP file to a temporary file next to `path`, renamed to `path` by Close: a
/// writer that fails or is destroyed unclosed leaves nothing at `path` (an earlier file there
/// stays as it was). Schemas and channels are written into the chunk that is open when they
/// are added, and again in the summary. Messages are written in the order given.
class McapWriter {
 public:
  /// @throws std::runtime_error when the temporary file cannot be created;
  ///   std::invalid_argument for a chunk size of 0.
  McapWriter(const std::filesystem::path& path, McapCompression compression,
             size_t chunk_bytes = 4 << 20);
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// Adds a schema and returns its id (1, 2, …). @throws std::logic_error after Close.
  uint16_t AddSchema(const std::string& name, const std::string& encoding, const std::string& data);
  /// Adds a channel and returns its id (0, 1, …). @throws std::invalid_argument for an
  ///   unknown schema id (0 is allowed: no schema) or a topic in use.
  uint16_t AddChannel(const std::string& topic, uint16_t schema_id,
                      const std::string& message_encoding,
                      const std::map<std::string, std::string>& metadata = {});
  /// Writes a message (publish time = log time, sequence counted per channel).
  /// @throws std::invalid_argument for an unknown channel; std::runtime_error when writing fails.
  void Write(uint16_t channel_id, uint64_t log_time_ns, std::string_view data);
  /// Writes the last chunk, the data end, the summary and the footer, and renames the file to
  /// its path. @throws std::runtime_error when writing or renaming fails (nothing is left).
  void Close();

  uint64_t messages() const { return message_count_; }
  uint32_t chunks() const { return static_cast<uint32_t>(chunk_indexes_.size()); }

 private:
  struct ChunkIndex {
    uint64_t start = 0, end = 0, offset = 0, length = 0;
    std::map<uint16_t, uint64_t> index_offsets;
    uint64_t index_length = 0, compressed = 0, uncompressed = 0;
  };
  void Emit(std::string_view bytes);
  void FlushChunk();

  std::filesystem::path path_, temp_;
  std::ofstream out_;
  McapCompression compression_;
  size_t chunk_bytes_;
  bool closed_ = false;
  uint64_t offset_ = 0;    // bytes written so far
  uint32_t data_crc_ = 0;  // of every byte written so far
  std::vector<McapSchema> schemas_;
  std::vector<McapChannel> channels_;
  std::map<uint16_t, uint32_t> sequence_;
  std::map<uint16_t, uint64_t> channel_counts_;
  uint64_t message_count_ = 0, first_time_ = 0, last_time_ = 0;
  // the open chunk: its records, its time span and each channel's (log time, offset)
  std::string chunk_;
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  bool chunk_has_messages_ = false;
  std::map<uint16_t, std::vector<std::pair<uint64_t, uint64_t>>> chunk_index_;
  std::vector<ChunkIndex> chunk_indexes_;
};

/// The statistics record of a file's summary.
struct McapStatistics {
  uint64_t message_count = 0;
  uint16_t schema_count = 0;
  uint32_t channel_count = 0, attachment_count = 0, metadata_count = 0, chunk_count = 0;
  uint64_t message_start_time = 0, message_end_time = 0;
  std::map<uint16_t, uint64_t> channel_message_counts;
};

/// What ReadMcap found in a file.
struct McapFile {
  std::string profile, library;  ///< of the header
  std::vector<McapSchema> schemas;
  std::vector<McapChannel> channels;
  std::vector<McapMessage> messages;  ///< in file order
  int chunks = 0;
  int chunk_indexes = 0;  ///< in the summary
  std::optional<McapStatistics> statistics;
  std::vector<std::pair<std::string, std::map<std::string, std::string>>> metadata;
  int attachments = 0;

  /// The channel of `topic`; nullptr when there is none.
  const McapChannel* Channel(std::string_view topic) const;
  /// The schema of `id`; nullptr when there is none.
  const McapSchema* Schema(uint16_t id) const;
  /// The messages on `topic`, in file order.
  std::vector<const McapMessage*> MessagesOn(std::string_view topic) const;
};

namespace internal {
/// MCAP's CRC-32 (IEEE 802.3, zlib's crc32) of `bytes`, continuing from `crc` (0 to start).
uint32_t McapCrc32(uint32_t crc, std::string_view bytes);
}  // namespace internal

/// Reads a whole MCAP file from memory. Errors (as values, one line naming the byte offset):
/// bad magic, a truncated file or record, a record that overruns its parent, an unknown
/// compression, a chunk or section whose CRC or size does not match, a message on an unknown
/// channel, a channel of an unknown schema, two records of one id that differ, statistics that
/// disagree with the messages read.
core::Result<McapFile> ReadMcap(std::span<const uint8_t> bytes);
/// ReadMcap of a file. An error also when the file cannot be read.
core::Result<McapFile> ReadMcapFile(const std::filesystem::path& path);

}  // namespace binpick::storage
