// A trial's candidates as the store keeps them (docs/storage.md#candidates): those that never
// reached the discriminator packed and rebuilt from the part's grasps, the rest as rows, on
// both back ends; and the pack's bytes.
#include "storage/candidate_pack.h"

#include <zlib.h>

#include <cstring>

#include <gtest/gtest.h>

#include "core/grasp_selection.h"
#include "core/gripper_model.h"
#include "core/random.h"
#include "storage/store.h"
#include "tests/storage/store_fixtures.h"

namespace binpick::storage {
namespace {

using core::CandidateFate;
using internal::CandidatePack;
using internal::DecodeCandidatePack;
using internal::EncodeCandidatePack;
using namespace store_testing;  // NOLINT(google-build-using-namespace)

// a grasp database of `n` grasps at analytic poses, openings from the default gripper
std::vector<core::GraspRecord> Database(int n) {
  std::vector<core::GraspRecord> db;
  for (int i = 0; i < n; ++i)
    db.push_back({SomePose(0.013 * i + 0.1), {0.2 + 0.001 * i, 0.2 + 0.001 * i}, 1.0 / (i + 3)});
  return db;
}

// a trial of `objects` poses and the database's candidates at them (core::MakeCandidates, as
// the pipeline makes them), with every fate: per object, grasp 0 chosen or lower-index with
// features and joints, grasp 1 predicted failure, 2 excluded, 3 unreachable, then boxes and
// later subsets
TrialRecord CandidateTrial(int64_t part, int objects, const std::vector<core::GraspRecord>& db) {
  TrialRecord t;
  t.part_id = part;
  std::vector<core::Pose> poses;
  for (int j = 0; j < objects; ++j) {
    PartPoseRecord p;
    p.part_id = part;
    p.X_WO = SomePose(0.7 + 0.31 * j);
    p.X_WO.translation() = Eigen::Vector3d(0.02 * j, -0.01 * j, 0.05);
    // an estimated pose's rotation, orthonormal to about 1e-4 only (single precision)
    p.X_WO.linear()(0, 1) += 1e-4 * j;
    t.poses.push_back(p);
    poses.push_back(p.X_WO);
  }
  const core::GripperModel gripper;
  const std::vector<core::GraspCandidate> made = core::MakeCandidates(db, poses, gripper);
  for (const core::GraspCandidate& m : made) {
    CandidateRecord c;
    c.object = m.object;
    c.grasp = m.grasp;
    c.grasp_W = m.grasp_W;
    c.stability = m.stability;
    c.subset = m.grasp % 4;
    switch (m.grasp) {
      case 0:
        c.fate = m.object == 0 ? CandidateFate::kChosen : CandidateFate::kLowerIndex;
        c.reachable = true;
        c.features = SomeFeatures(10 + m.object);
        c.joints = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6};
        break;
      case 1:
        c.fate = CandidateFate::kPredictedFailure;
        c.reachable = true;
        c.features = SomeFeatures(3);
        c.model_id = std::nullopt;
        c.prediction = core::Prediction{false, -0.5};
        break;
      case 2:
        c.fate = CandidateFate::kExcluded;
        c.reachable = true;
        c.joints = {1, 2, 3, 4, 5, 6};
        break;
      case 3:
        c.fate = CandidateFate::kUnreachable;
        break;
      default:
        c.fate = m.grasp % 2 == 0 ? CandidateFate::kCollidesWithBox : CandidateFate::kLaterSubset;
        c.reachable = m.grasp % 2 == 0;
    }
    t.candidates.push_back(c);
  }
  t.chosen_candidate = 0;
  t.executed_grasp = t.candidates[0].grasp_W;
  t.features = t.candidates[0].features;
  return t;
}

// the first value `sql` gives on the test's store, either back end
int64_t Value(BackEnd b, const std::string& where, const std::string& sql) {
  const std::vector<std::string> rows = b == BackEnd::kSqlite
                                            ? binpick::testing::SqliteRows(where, sql)
                                            : binpick::testing::PostgresRows(where, sql);
  return rows.empty() ? -1 : std::stoll(rows.front());
}

TEST_P(AnyStoreTest, CandidatesOffTheDiscriminatorArePackedAndComeBackAsTheyWere) {
  auto store = Create();
  const std::vector<core::GraspRecord> db = Database(40);
  const int64_t part = store->AddPart("bracket", "stl", std::vector<uint8_t>{1, 2});
  store->SetGraspDatabase(part, db);
  const TrialRecord in = CandidateTrial(part, 3, db);
  ASSERT_EQ(in.candidates.size(), 120u);
  const int64_t id = store->AddTrial(in);
  // per object, grasps 0 to 2 carry features, a prediction or joints: 9 rows, 111 packed
  EXPECT_EQ(Value(GetParam(), path_, "SELECT count(*) FROM candidates"), 9);
  EXPECT_EQ(Value(GetParam(), path_, "SELECT packed FROM candidate_packs"), 111);
  // their fates, for queries that cannot open a pack
  const std::string fates = "SELECT fates FROM candidate_packs";
  EXPECT_EQ(
      GetParam() == BackEnd::kSqlite ? binpick::testing::SqliteRows(path_, fates)
                                     : binpick::testing::PostgresRows(path_, fates),
      std::vector<std::string>{R"({"unreachable":3,"collides-with-box":54,"later-subset":54})"});
  const auto out = store->LoadTrial(id);
  ASSERT_TRUE(out);
  ASSERT_EQ(out->candidates.size(), in.candidates.size());
  // the same trial without a part: every candidate a row, as before schema 13
  TrialRecord unpacked = in;
  unpacked.part_id.reset();
  for (PartPoseRecord& p : unpacked.poses) p.part_id.reset();
  const auto rows = store->LoadTrial(store->AddTrial(unpacked));
  ASSERT_TRUE(rows);
  ASSERT_EQ(rows->candidates.size(), in.candidates.size());
  for (std::size_t i = 0; i < in.candidates.size(); ++i) {
    const CandidateRecord& a = in.candidates[i];
    const CandidateRecord& b = out->candidates[i];
    SCOPED_TRACE("candidate " + std::to_string(i));
    EXPECT_EQ(b.object, a.object);
    EXPECT_EQ(b.grasp, a.grasp);
    EXPECT_EQ(b.fate, a.fate);
    EXPECT_EQ(b.subset, a.subset);
    EXPECT_EQ(b.reachable, a.reachable);
    EXPECT_EQ(b.stability, a.stability);
    EXPECT_EQ(b.grasp_W.preshape_opening, a.grasp_W.preshape_opening);
    EXPECT_EQ(b.grasp_W.grasp_opening, a.grasp_W.grasp_opening);
    // as a row reads it back: through a unit quaternion, as the written trial's rows hold it
    EXPECT_LE(
        (b.grasp_W.X_WG.matrix() - rows->candidates[i].grasp_W.X_WG.matrix()).cwiseAbs().maxCoeff(),
        1e-12);
    EXPECT_EQ(b.grasp_W.X_WG.translation(), rows->candidates[i].grasp_W.X_WG.translation());
    EXPECT_EQ(b.features.has_value(), a.features.has_value());
    EXPECT_EQ(b.prediction.has_value(), a.prediction.has_value());
    EXPECT_EQ(b.joints, a.joints);
  }
  EXPECT_TRUE(store->CheckIntegrity()) << store->CheckIntegrity().error();
  // the grasps the packs are read through stay as they are
  EXPECT_THROW(store->SetGraspDatabase(part, Database(41)), std::invalid_argument);
  EXPECT_EQ(store->LoadGraspDatabase(part).size(), 40u);
}

TEST_P(AnyStoreTest, CandidatesTheGraspsDoNotRebuildStayRows) {
  auto store = Create();
  const std::vector<core::GraspRecord> db = Database(20);
  const int64_t part = store->AddPart("bracket", "stl", std::vector<uint8_t>{1, 2});
  store->SetGraspDatabase(part, db);
  TrialRecord in = CandidateTrial(part, 2, db);
  // a wrist pose 1 µm off its grasp's, a stability of another database, a grasp beyond it
  in.candidates[5].grasp_W.X_WG.translation().x() += 1e-6;
  in.candidates[6].stability += 1e-3;
  in.candidates[7].grasp = 25;
  // and a trial of a part without grasps keeps every candidate a row
  TrialRecord bare = CandidateTrial(part, 1, db);
  bare.part_id = store->AddPart("tee", "stl", std::vector<uint8_t>{3});
  for (PartPoseRecord& p : bare.poses) p.part_id = bare.part_id;
  const std::vector<int64_t> ids = store->AddTrials({in, bare});
  EXPECT_EQ(Value(GetParam(), path_, "SELECT packed FROM candidate_packs"), 40 - 6 - 3);
  EXPECT_EQ(Value(GetParam(), path_, "SELECT count(*) FROM candidate_packs"), 1);
  const auto out = store->LoadTrial(ids[0]);
  ASSERT_TRUE(out);
  EXPECT_EQ(out->candidates[5].grasp_W.X_WG.translation().x(),
            in.candidates[5].grasp_W.X_WG.translation().x());
  EXPECT_EQ(out->candidates[6].stability, in.candidates[6].stability);
  EXPECT_EQ(out->candidates[7].grasp, 25);
  EXPECT_EQ(store->LoadTrial(ids[1])->candidates.size(), 20u);
  EXPECT_TRUE(store->CheckIntegrity()) << store->CheckIntegrity().error();
}

TEST_P(AnyStoreTest, ADamagedPackIsAnErrorNamingItsTrial) {
  auto store = Create();
  const std::vector<core::GraspRecord> db = Database(10);
  const int64_t part = store->AddPart("bracket", "stl", std::vector<uint8_t>{1, 2});
  store->SetGraspDatabase(part, db);
  const int64_t id = store->AddTrial(CandidateTrial(part, 2, db));
  if (GetParam() == BackEnd::kSqlite) {
    binpick::testing::SqliteRows(path_, "UPDATE candidate_packs SET data = substr(data, 1, 12)");
  } else {
    ASSERT_EQ(binpick::testing::PostgresExec(
                  path_, "UPDATE candidate_packs SET data = substring(data from 1 for 12)"),
              "");
  }
  try {
    (void)store->LoadTrial(id);
    ADD_FAILURE() << "a damaged pack loaded";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("trial " + std::to_string(id) + ": candidate pack"),
              std::string::npos)
        << e.what();
  }
  const auto check = store->CheckIntegrity();
  ASSERT_FALSE(check);
  EXPECT_NE(check.error().find("candidate pack"), std::string::npos) << check.error();
}

CandidatePack SomePack() {
  CandidatePack p;
  for (int j = 0; j < 13; ++j) p.objects.push_back(SomePose(0.1 * j));
  p.preshape_opening = 0.085;
  p.openings = {{0, 0.01}, {3, 0.02}, {900, 0.03}};
  p.candidates = {{0, 0, 0, 1, false, CandidateFate::kUnreachable},
                  {4, 0, 3, 2, true, CandidateFate::kCollidesWithBox},
                  {5, 1, 900, 0, false, CandidateFate::kLaterSubset},
                  {70000, 12, 0, 9, true, CandidateFate::kLaterSubset}};
  return p;
}

TEST(CandidatePack, RoundTripsAndEveryTruncationOrFlippedByteIsAnErrorOrTheSamePack) {
  const CandidatePack in = SomePack();
  const std::vector<uint8_t> bytes = EncodeCandidatePack(in);
  const auto decoded = DecodeCandidatePack(bytes);
  ASSERT_TRUE(decoded) << decoded.error();
  const CandidatePack& out = decoded.value();
  ASSERT_EQ(out.objects.size(), in.objects.size());
  for (std::size_t j = 0; j < in.objects.size(); ++j)
    EXPECT_EQ(out.objects[j].matrix(), in.objects[j].matrix());  // bit for bit
  EXPECT_EQ(out.preshape_opening, in.preshape_opening);
  EXPECT_EQ(out.openings, in.openings);
  ASSERT_EQ(out.candidates.size(), in.candidates.size());
  for (std::size_t i = 0; i < in.candidates.size(); ++i) {
    EXPECT_EQ(out.candidates[i].index, in.candidates[i].index);
    EXPECT_EQ(out.candidates[i].object, in.candidates[i].object);
    EXPECT_EQ(out.candidates[i].grasp, in.candidates[i].grasp);
    EXPECT_EQ(out.candidates[i].subset, in.candidates[i].subset);
    EXPECT_EQ(out.candidates[i].reachable, in.candidates[i].reachable);
    EXPECT_EQ(out.candidates[i].fate, in.candidates[i].fate);
  }
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    const std::vector<uint8_t> cut(bytes.begin(), bytes.begin() + static_cast<long>(n));
    EXPECT_FALSE(DecodeCandidatePack(cut)) << "truncated to " << n;
  }
  // a flipped byte of the compressed stream fails zlib's check, or of the header its magic
  // or size
  for (std::size_t n = 0; n < bytes.size(); ++n) {
    std::vector<uint8_t> flipped = bytes;
    flipped[n] ^= 0x5a;
    EXPECT_FALSE(DecodeCandidatePack(flipped)) << "byte " << n;
  }
}

// the pack's header around `payload`, deflated as the encoder does
std::vector<uint8_t> Wrapped(const std::vector<uint8_t>& payload) {
  uLongf size = compressBound(static_cast<uLong>(payload.size()));
  std::vector<uint8_t> out(8 + size);
  const uint32_t magic = 0x314b5042;
  const auto raw = static_cast<uint32_t>(payload.size());
  std::memcpy(out.data(), &magic, 4);
  std::memcpy(out.data() + 4, &raw, 4);
  EXPECT_EQ(compress2(out.data() + 8, &size, payload.data(), static_cast<uLong>(payload.size()), 6),
            Z_OK);
  out.resize(8 + size);
  return out;
}

TEST(CandidatePack, AnyPayloadDecodesToAPackThatKeepsItsCountsOrToAnError) {
  // valid payloads with one byte changed, and random ones, behind a valid header: the parser
  // itself meets them (zlib's checksum does not stop them)
  const std::vector<uint8_t> bytes = EncodeCandidatePack(SomePack());
  uint32_t raw = 0;
  std::memcpy(&raw, bytes.data() + 4, 4);
  std::vector<uint8_t> payload(raw);
  uLongf got = raw;
  ASSERT_EQ(uncompress(payload.data(), &got, bytes.data() + 8, bytes.size() - 8), Z_OK);
  core::Rng rng(41);
  int decoded = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    std::vector<uint8_t> p = payload;
    if (trial % 2 == 0) {
      p[core::UniformIndex(rng, p.size())] = static_cast<uint8_t>(core::UniformIndex(rng, 256));
    } else {
      p.resize(core::UniformIndex(rng, 300));
      for (uint8_t& b : p) b = static_cast<uint8_t>(core::UniformIndex(rng, 256));
    }
    const auto out = DecodeCandidatePack(Wrapped(p));
    if (!out) continue;
    ++decoded;
    // what decodes is consistent: increasing indices, each object with its pose
    int previous = -1;
    for (const auto& c : out.value().candidates) {
      EXPECT_GT(c.index, previous);
      previous = c.index;
      EXPECT_LT(c.object, static_cast<int>(out.value().objects.size()));
    }
  }
  EXPECT_GT(decoded, 0);  // some changed bytes (a subset, an opening) still make a pack
}

TEST(CandidatePack, RefusesWhatItCannotEncode) {
  CandidatePack p = SomePack();
  std::swap(p.candidates[0], p.candidates[1]);
  EXPECT_THROW(EncodeCandidatePack(p), std::invalid_argument);
  p = SomePack();
  p.candidates[2].grasp = 901;  // no opening
  EXPECT_THROW(EncodeCandidatePack(p), std::invalid_argument);
  p = SomePack();
  p.openings = {{3, 0.02}, {0, 0.01}, {900, 0.03}};
  EXPECT_THROW(EncodeCandidatePack(p), std::invalid_argument);
  p = SomePack();
  p.objects.resize(12);  // candidate 3's object 12 has no pose
  EXPECT_THROW(EncodeCandidatePack(p), std::invalid_argument);
}

}  // namespace
}  // namespace binpick::storage
