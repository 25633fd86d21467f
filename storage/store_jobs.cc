// Collection jobs: many collectors, in processes or on machines of their own, share one job's
// piles by claiming them through the store (docs/storage.md#many-writers).
#include "core/error.h"
#include "storage/database.h"
#include "storage/store.h"
#include "storage/store_impl.h"

namespace binpick::storage {

using core::Result;
using internal::Dialect;
using internal::NowUtc;
using internal::Transaction;

namespace {

// the database's clock in unix seconds: every collector's claims lapse by one clock
const char* NowSeconds(Dialect d) {
  return d == Dialect::kPostgres ? "extract(epoch from clock_timestamp())"
                                 : "((julianday('now') - 2440587.5) * 86400.0)";
}

}  // namespace

Result<JobStatus> Store::StartJob(const std::string& name, const std::string& settings, int piles) {
  BINPICK_THROW_UNLESS(!name.empty(), "a job needs a name");
  BINPICK_THROW_UNLESS(piles >= 1, "job " << name << ": piles " << piles << " must be at least 1");
  {
    Transaction tx(impl_->raw());
    // Collectors started at one moment all try to create the job: one insert wins, the others'
    // wait for it to commit and then do nothing, and they join the job it made.
    auto add = impl_->Prepare(
        "INSERT INTO jobs (name, settings, piles, created_at) VALUES (?, ?, ?, ?) "
        "ON CONFLICT (name) DO NOTHING RETURNING name");
    add.Bind(1, name).Bind(2, settings).Bind(3, piles).Bind(4, NowUtc());
    const bool made = add.Step();
    add.Reset();
    if (made) {
      auto pile = impl_->Prepare("INSERT INTO job_piles (job, pile) VALUES (?, ?)");
      for (int k = 0; k < piles; ++k) {
        pile.Bind(1, name).Bind(2, k);
        pile.Run();
      }
    } else {
      auto find = impl_->Prepare("SELECT settings, piles FROM jobs WHERE name = ?");
      find.Bind(1, name);
      BINPICK_DEMAND(find.Step());  // the conflicting row is committed and stays
      const std::string had = find.Text(0);
      const int64_t had_piles = find.Int(1);
      find.Reset();
      if (had != settings || had_piles != piles) {
        return Result<JobStatus>::Error(
            "job " + name + " was started with " + std::to_string(had_piles) + " piles and " + had +
            "; this asks for " + std::to_string(piles) + " piles and " + settings +
            ": use the same settings, or another --job name");
      }
    }
    tx.Commit();
  }
  return Result<JobStatus>::Ok(*Job(name));
}

std::optional<JobStatus> Store::Job(const std::string& name) const {
  auto s = impl_->Prepare(
      "SELECT j.piles, "
      "(SELECT count(*) FROM job_piles p WHERE p.job = j.name AND p.state = 'pending'), "
      "(SELECT count(*) FROM job_piles p WHERE p.job = j.name AND p.state = 'claimed'), "
      "(SELECT count(*) FROM job_piles p WHERE p.job = j.name AND p.state = 'done'), "
      "(SELECT coalesce(sum(p.trials), 0) FROM job_piles p WHERE p.job = j.name), "
      "(SELECT count(*) FROM job_piles p WHERE p.job = j.name AND p.claims > 1) "
      "FROM jobs j WHERE j.name = ?");
  s.Bind(1, name);
  if (!s.Step()) return std::nullopt;
  JobStatus st;
  st.piles = static_cast<int>(s.Int(0));
  st.pending = static_cast<int>(s.Int(1));
  st.claimed = static_cast<int>(s.Int(2));
  st.done = static_cast<int>(s.Int(3));
  st.trials = s.Int(4);
  st.reclaimed = static_cast<int>(s.Int(5));
  return st;
}

PileClaim Store::ClaimPile(const std::string& job, const std::string& worker,
                           double lease_seconds) {
  const Dialect d = impl_->dialect();
  const std::string now = NowSeconds(d);
  Transaction tx(impl_->raw());
  // PostgreSQL: rows another claimer has locked are skipped, not waited for
  auto free = impl_->Prepare(
      std::string("SELECT pile FROM job_piles WHERE job = ? AND (state = 'pending' OR "
                  "(state = 'claimed' AND expires_at < ") +
      now + ")) ORDER BY pile LIMIT 1" +
      (d == Dialect::kPostgres ? " FOR UPDATE SKIP LOCKED" : ""));
  free.Bind(1, job);
  PileClaim claim;
  if (free.Step()) {
    claim.kind = PileClaim::Kind::kClaimed;
    claim.pile = static_cast<int>(free.Int(0));
    free.Reset();
    auto take = impl_->Prepare(
        "UPDATE job_piles SET state = 'claimed', worker = ?, claims = "
        "claims + 1, expires_at = " +
        now + " + ? WHERE job = ? AND pile = ?");
    take.Bind(1, worker).Bind(2, lease_seconds).Bind(3, job).Bind(4, claim.pile);
    take.Run();
  } else {
    free.Reset();
    auto open = impl_->Prepare("SELECT count(*) FROM job_piles WHERE job = ? AND state != 'done'");
    open.Bind(1, job);
    open.Step();
    claim.kind = open.Int(0) > 0 ? PileClaim::Kind::kWait : PileClaim::Kind::kDone;
  }
  tx.Commit();
  return claim;
}

void Store::RenewClaims(const std::string& job, const std::string& worker, double lease_seconds) {
  Transaction tx(impl_->raw());
  auto s = impl_->Prepare(std::string("UPDATE job_piles SET expires_at = ") +
                          NowSeconds(impl_->dialect()) +
                          " + ? WHERE job = ? AND worker = ? AND state = 'claimed'");
  s.Bind(1, lease_seconds).Bind(2, job).Bind(3, worker);
  s.Run();
  tx.Commit();
}

void Store::ReleaseClaims(const std::string& job, const std::string& worker) {
  Transaction tx(impl_->raw());
  auto s = impl_->Prepare(
      "UPDATE job_piles SET state = 'pending', worker = NULL, expires_at = NULL "
      "WHERE job = ? AND worker = ? AND state = 'claimed'");
  s.Bind(1, job).Bind(2, worker);
  s.Run();
  tx.Commit();
}

std::optional<std::vector<int64_t>> Store::CompletePile(const std::string& job, int pile,
                                                        const std::string& worker,
                                                        const std::vector<TrialRecord>& trials) {
  for (const TrialRecord& t : trials) impl_->CheckTrial(t);
  impl_->pending_grasps.clear();
  Transaction tx(impl_->raw());
  // the claim is still this worker's, or the pile is someone else's now and nothing is written
  auto done = impl_->Prepare(
      "UPDATE job_piles SET state = 'done', trials = ?, expires_at = NULL "
      "WHERE job = ? AND pile = ? AND worker = ? AND state = 'claimed' RETURNING pile");
  done.Bind(1, static_cast<int64_t>(trials.size())).Bind(2, job).Bind(3, pile).Bind(4, worker);
  const bool mine = done.Step();
  done.Reset();
  if (!mine) return std::nullopt;  // the transaction rolls back
  std::vector<int64_t> ids;
  ids.reserve(trials.size());
  for (const TrialRecord& t : trials) {
    const int64_t id = impl_->WriteTrial(t);
    ids.push_back(id);
    for (const PredictionRecord& p : t.predictions) {
      auto s = impl_->Prepare(internal::kUpsertPrediction);
      s.Bind(1, p.model_id)
          .Bind(2, id)
          .Bind(3, p.prediction.success ? 1 : 0)
          .Bind(4, p.prediction.score)
          .Bind(5, NowUtc());
      s.Run();
    }
  }
  tx.Commit();
  impl_->GraspsCommitted();
  return ids;
}

}  // namespace binpick::storage
