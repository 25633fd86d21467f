// The candidate pack's bytes (storage/candidate_pack.h).
#include "storage/candidate_pack.h"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "core/error.h"

namespace binpick::storage::internal {

using core::CandidateFate;

namespace {

constexpr uint32_t kPackMagic = 0x314b5042;  // "BPK1"
// a pack larger than this when inflated is refused (a trial's pack is tens of kilobytes)
constexpr uint32_t kMaxPayload = 256u << 20;

// the fates' codes in the pack, fixed whatever the enum's order becomes
constexpr std::array<CandidateFate, 7> kFateCodes = {
    CandidateFate::kChosen,     CandidateFate::kUnreachable,      CandidateFate::kCollidesWithBox,
    CandidateFate::kExcluded,   CandidateFate::kPredictedFailure, CandidateFate::kLowerIndex,
    CandidateFate::kLaterSubset};

uint8_t FateCode(CandidateFate f) {
  for (std::size_t k = 0; k < kFateCodes.size(); ++k) {
    if (kFateCodes[k] == f) return static_cast<uint8_t>(k);
  }
  BINPICK_DEMAND(false);  // every fate has a code
  return 0;
}

void PutVarint(std::vector<uint8_t>& out, uint64_t v) {
  do {
    uint8_t byte = v & 0x7f;
    v >>= 7;
    if (v != 0) byte |= 0x80;
    out.push_back(byte);
  } while (v != 0);
}
uint64_t ZigZag(int64_t v) {
  return (static_cast<uint64_t>(v) << 1) ^ static_cast<uint64_t>(v >> 63);
}
int64_t UnZigZag(uint64_t v) { return static_cast<int64_t>(v >> 1) ^ -static_cast<int64_t>(v & 1); }

void PutDouble(std::vector<uint8_t>& out, double v) {
  uint8_t b[8];
  std::memcpy(b, &v, 8);
  out.insert(out.end(), b, b + 8);
}

// reads the payload front to back; every read checks the bytes left
class Reader {
 public:
  explicit Reader(std::span<const uint8_t> bytes) : bytes_(bytes) {}
  bool Varint(uint64_t& v) {
    v = 0;
    for (int shift = 0; shift < 64; shift += 7) {
      if (at_ >= bytes_.size()) return false;
      const uint8_t byte = bytes_[at_++];
      v |= static_cast<uint64_t>(byte & 0x7f) << shift;
      if ((byte & 0x80) == 0) return true;
    }
    return false;
  }
  // a varint that fits an int >= 0
  bool Count(int64_t& v) {
    uint64_t u = 0;
    if (!Varint(u) || u > static_cast<uint64_t>(std::numeric_limits<int>::max())) return false;
    v = static_cast<int64_t>(u);
    return true;
  }
  bool Double(double& v) {
    if (bytes_.size() - at_ < 8) return false;
    std::memcpy(&v, bytes_.data() + at_, 8);
    at_ += 8;
    return true;
  }
  bool Byte(uint8_t& v) {
    if (at_ >= bytes_.size()) return false;
    v = bytes_[at_++];
    return true;
  }
  std::size_t left() const { return bytes_.size() - at_; }

 private:
  std::span<const uint8_t> bytes_;
  std::size_t at_ = 0;
};

}  // namespace

std::vector<uint8_t> EncodeCandidatePack(const CandidatePack& pack) {
  const std::vector<PackedCandidate>& c = pack.candidates;
  std::vector<uint8_t> p;
  p.reserve(16 + pack.openings.size() * 10 + c.size() * 6);
  PutVarint(p, c.size());
  PutVarint(p, pack.objects.size());
  for (const core::Pose& X : pack.objects) {
    const Eigen::Matrix3d R = X.linear();
    for (int k = 0; k < 9; ++k) PutDouble(p, R.data()[k]);
    for (int k = 0; k < 3; ++k) PutDouble(p, X.translation()[k]);
  }
  PutDouble(p, pack.preshape_opening);
  PutVarint(p, pack.openings.size());
  int64_t previous = -1;
  for (const auto& [grasp, opening] : pack.openings) {
    BINPICK_THROW_UNLESS(grasp > previous,
                         "candidate pack: opening of grasp " << grasp << " is not increasing");
    PutVarint(p, static_cast<uint64_t>(grasp - previous));
    previous = grasp;
  }
  for (const auto& [grasp, opening] : pack.openings) PutDouble(p, opening);
  previous = -1;
  for (const PackedCandidate& k : c) {
    BINPICK_THROW_UNLESS(k.index > previous,
                         "candidate pack: index " << k.index << " is not increasing");
    PutVarint(p, static_cast<uint64_t>(k.index - previous));
    previous = k.index;
  }
  for (const PackedCandidate& k : c) {
    BINPICK_THROW_UNLESS(k.object >= 0 && k.object < static_cast<int>(pack.objects.size()),
                         "candidate pack: object " << k.object << " has no pose");
    PutVarint(p, static_cast<uint64_t>(k.object));
  }
  int64_t grasp = 0;
  for (const PackedCandidate& k : c) {
    BINPICK_THROW_UNLESS(k.grasp >= 0, "candidate pack: grasp " << k.grasp << " is negative");
    PutVarint(p, ZigZag(k.grasp - grasp));
    grasp = k.grasp;
  }
  for (const PackedCandidate& k : c) {
    BINPICK_THROW_UNLESS(k.subset >= 0, "candidate pack: subset " << k.subset << " is negative");
    PutVarint(p, static_cast<uint64_t>(k.subset));
  }
  for (const PackedCandidate& k : c) {
    p.push_back(static_cast<uint8_t>(FateCode(k.fate) << 1 | (k.reachable ? 1 : 0)));
  }
  // every candidate's grasp has its opening
  std::size_t o = 0;
  std::vector<int> grasps;
  grasps.reserve(c.size());
  for (const PackedCandidate& k : c) grasps.push_back(k.grasp);
  std::sort(grasps.begin(), grasps.end());
  for (const int g : grasps) {
    while (o < pack.openings.size() && pack.openings[o].first < g) ++o;
    BINPICK_THROW_UNLESS(o < pack.openings.size() && pack.openings[o].first == g,
                         "candidate pack: grasp " << g << " has no opening");
  }

  uLongf size = compressBound(static_cast<uLong>(p.size()));
  std::vector<uint8_t> out(8 + size);
  const auto raw = static_cast<uint32_t>(p.size());
  std::memcpy(out.data(), &kPackMagic, 4);
  std::memcpy(out.data() + 4, &raw, 4);
  if (compress2(out.data() + 8, &size, p.data(), static_cast<uLong>(p.size()), 6) != Z_OK)
    throw std::runtime_error("zlib could not compress a candidate pack");
  out.resize(8 + size);
  return out;
}

core::Result<CandidatePack> DecodeCandidatePack(std::span<const uint8_t> bytes) {
  using R = core::Result<CandidatePack>;
  if (bytes.size() < 8) return R::Error("candidate pack is truncated");
  uint32_t magic = 0;
  uint32_t raw = 0;
  std::memcpy(&magic, bytes.data(), 4);
  std::memcpy(&raw, bytes.data() + 4, 4);
  if (magic != kPackMagic) return R::Error("candidate pack has a bad magic number");
  if (raw > kMaxPayload) return R::Error("candidate pack claims " + std::to_string(raw) + " bytes");
  std::vector<uint8_t> p(raw);
  uLongf got = raw;
  if (uncompress(p.data(), &got, bytes.data() + 8, static_cast<uLong>(bytes.size() - 8)) != Z_OK ||
      got != raw) {
    return R::Error("candidate pack does not inflate to its size");
  }
  Reader in(p);
  CandidatePack pack;
  int64_t n = 0;
  int64_t objects = 0;
  int64_t m = 0;
  const auto bad = [](const std::string& what) { return R::Error("candidate pack: " + what); };
  if (!in.Count(n) || !in.Count(objects)) return bad("the header is truncated");
  if (static_cast<std::size_t>(objects) > in.left() / 96) return bad("its poses exceed its bytes");
  pack.objects.resize(static_cast<std::size_t>(objects));
  for (core::Pose& X : pack.objects) {
    Eigen::Matrix3d rotation;
    Eigen::Vector3d t;
    for (int k = 0; k < 9; ++k) in.Double(rotation.data()[k]);
    for (int k = 0; k < 3; ++k) in.Double(t[k]);
    X = core::Pose::Identity();
    X.linear() = rotation;
    X.translation() = t;
  }
  if (!in.Double(pack.preshape_opening) || !in.Count(m)) return bad("the header is truncated");
  // each candidate takes at least 5 bytes, each opening 9: a count beyond the bytes is a lie
  if (static_cast<std::size_t>(m) > in.left() / 9 || static_cast<std::size_t>(n) > in.left() / 5)
    return bad("its counts exceed its bytes");
  pack.openings.resize(static_cast<std::size_t>(m));
  int64_t previous = -1;
  for (auto& [grasp, opening] : pack.openings) {
    int64_t d = 0;
    if (!in.Count(d) || d == 0) return bad("an opening's grasp is truncated or repeated");
    previous += d;
    if (previous > std::numeric_limits<int>::max()) return bad("an opening's grasp overflows");
    grasp = static_cast<int>(previous);
  }
  for (auto& [grasp, opening] : pack.openings) {
    if (!in.Double(opening)) return bad("the openings are truncated");
  }
  std::vector<PackedCandidate>& c = pack.candidates;
  c.resize(static_cast<std::size_t>(n));
  previous = -1;
  for (PackedCandidate& k : c) {
    int64_t d = 0;
    if (!in.Count(d) || d == 0) return bad("an index is truncated or repeated");
    previous += d;
    if (previous > std::numeric_limits<int>::max()) return bad("an index overflows");
    k.index = static_cast<int>(previous);
  }
  for (PackedCandidate& k : c) {
    int64_t v = 0;
    if (!in.Count(v)) return bad("the objects are truncated");
    if (v >= objects) return bad("candidate " + std::to_string(k.index) + " has no pose");
    k.object = static_cast<int>(v);
  }
  int64_t grasp = 0;
  for (PackedCandidate& k : c) {
    uint64_t z = 0;
    if (!in.Varint(z)) return bad("the grasps are truncated");
    grasp += UnZigZag(z);
    if (grasp < 0 || grasp > std::numeric_limits<int>::max()) return bad("a grasp is out of range");
    k.grasp = static_cast<int>(grasp);
  }
  for (PackedCandidate& k : c) {
    int64_t v = 0;
    if (!in.Count(v)) return bad("the subsets are truncated");
    k.subset = static_cast<int>(v);
  }
  for (PackedCandidate& k : c) {
    uint8_t b = 0;
    if (!in.Byte(b)) return bad("the fates are truncated");
    if ((b >> 1) >= kFateCodes.size()) return bad("fate code " + std::to_string(b >> 1));
    k.fate = kFateCodes[b >> 1];
    k.reachable = (b & 1) != 0;
  }
  if (in.left() != 0) return bad(std::to_string(in.left()) + " bytes after its end");
  return R::Ok(std::move(pack));
}

}  // namespace binpick::storage::internal
