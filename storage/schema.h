#pragma once
/// @file
/// The store's schema and its forward migrations. Internal to binpick_storage.

namespace binpick::storage::internal {

/// PRAGMA application_id of a binpick store ("BPK1").
inline constexpr int kApplicationId = 0x42504B31;

/// Migration i takes a store from schema version i to i + 1. Index 0 creates the schema on an
/// empty database. Each runs inside one transaction.
inline constexpr const char* kMigrations[] = {
    // 0 -> 1
    R"sql(
CREATE TABLE store_info (
  key   TEXT PRIMARY KEY,
  value TEXT NOT NULL
) WITHOUT ROWID;

CREATE TABLE parts (
  id          INTEGER PRIMARY KEY,
  name        TEXT NOT NULL UNIQUE,
  units       TEXT NOT NULL DEFAULT 'm',
  mesh_format TEXT NOT NULL CHECK (mesh_format IN ('stl', 'ply')),
  mesh        BLOB NOT NULL,
  created_at  TEXT NOT NULL
);

CREATE TABLE grippers (
  id         INTEGER PRIMARY KEY,
  name       TEXT NOT NULL,
  model_json TEXT NOT NULL,
  created_at TEXT NOT NULL
);

CREATE TABLE grasps (
  part_id   INTEGER NOT NULL REFERENCES parts(id) ON DELETE CASCADE,
  idx       INTEGER NOT NULL,
  px REAL NOT NULL, py REAL NOT NULL, pz REAL NOT NULL,
  qw REAL NOT NULL, qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL,
  theta1    REAL NOT NULL,
  theta2    REAL NOT NULL,
  stability REAL NOT NULL,
  PRIMARY KEY (part_id, idx)
) WITHOUT ROWID;

CREATE TABLE trials (
  id               INTEGER PRIMARY KEY,
  created_at       TEXT NOT NULL,
  source           TEXT NOT NULL CHECK (source IN ('simulated', 'real', 'imported', 'synthetic')),
  source_detail    TEXT NOT NULL DEFAULT '',
  seed             INTEGER,
  part_id          INTEGER REFERENCES parts(id),
  gripper_id       INTEGER REFERENCES grippers(id),
  outcome          TEXT NOT NULL CHECK (outcome IN ('success', 'failure', 'unknown')),
  label            TEXT NOT NULL CHECK (label IN ('success', 'failure', 'unlabelled')),
  label_version    INTEGER NOT NULL DEFAULT 0,
  chosen_candidate INTEGER,
  grasp_px REAL, grasp_py REAL, grasp_pz REAL,
  grasp_qw REAL, grasp_qx REAL, grasp_qy REAL, grasp_qz REAL,
  grasp_preshape   REAL,
  grasp_opening    REAL,
  n                INTEGER,
  sum_h            REAL,
  sum_d            REAL,
  histogram        BLOB,
  removed_as_target INTEGER,
  pose_count       INTEGER NOT NULL,
  candidate_count  INTEGER NOT NULL,
  contact_count    INTEGER NOT NULL
);
-- a covering index of what a listing reads: scanning it touches a tenth of the table's pages
CREATE INDEX trials_listing ON trials(id, label, outcome, source, part_id, n);
CREATE INDEX trials_by_label ON trials(label);

CREATE TABLE sensor_data (
  trial_id   INTEGER PRIMARY KEY REFERENCES trials(id) ON DELETE CASCADE,
  kind       TEXT NOT NULL CHECK (kind IN ('depth_png', 'cloud')),
  data       BLOB NOT NULL,
  points     INTEGER NOT NULL,
  width INTEGER, height INTEGER, fx REAL, fy REAL, cx REAL, cy REAL, depth_unit REAL,
  cam_px REAL, cam_py REAL, cam_pz REAL, cam_qw REAL, cam_qx REAL, cam_qy REAL, cam_qz REAL
);

CREATE TABLE part_poses (
  trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  idx      INTEGER NOT NULL,
  part_id  INTEGER REFERENCES parts(id),
  px REAL NOT NULL, py REAL NOT NULL, pz REAL NOT NULL,
  qw REAL NOT NULL, qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL,
  error    REAL NOT NULL,
  true_px REAL, true_py REAL, true_pz REAL, true_qw REAL, true_qx REAL, true_qy REAL, true_qz REAL,
  PRIMARY KEY (trial_id, idx)
) WITHOUT ROWID;

CREATE TABLE candidates (
  trial_id   INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  idx        INTEGER NOT NULL,
  object_idx INTEGER NOT NULL,
  grasp_idx  INTEGER NOT NULL,
  px REAL NOT NULL, py REAL NOT NULL, pz REAL NOT NULL,
  qw REAL NOT NULL, qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL,
  preshape   REAL NOT NULL,
  opening    REAL NOT NULL,
  stability  REAL NOT NULL,
  subset     INTEGER NOT NULL,
  reachable  INTEGER NOT NULL,
  fate       TEXT NOT NULL CHECK (fate IN ('chosen', 'unreachable', 'predicted-failure', 'lower-index', 'later-subset')),
  n INTEGER, sum_h REAL, sum_d REAL, histogram BLOB, removed_as_target INTEGER,
  model_id   INTEGER REFERENCES models(id),
  predicted  INTEGER,
  score      REAL,
  PRIMARY KEY (trial_id, idx)
) WITHOUT ROWID;

CREATE TABLE contacts (
  trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  idx      INTEGER NOT NULL,
  finger   INTEGER NOT NULL CHECK (finger IN (-1, 1)),
  part_idx INTEGER NOT NULL,
  phase    TEXT NOT NULL CHECK (phase IN ('approach', 'closing', 'lift', 'transfer')),
  time     REAL NOT NULL,
  PRIMARY KEY (trial_id, idx)
) WITHOUT ROWID;

CREATE TABLE label_changes (
  id         INTEGER PRIMARY KEY,
  trial_id   INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  version    INTEGER NOT NULL,
  old_label  TEXT CHECK (old_label IN ('success', 'failure', 'unlabelled')),
  new_label  TEXT NOT NULL CHECK (new_label IN ('success', 'failure', 'unlabelled')),
  changed_by TEXT NOT NULL,
  changed_at TEXT NOT NULL,
  reason     TEXT NOT NULL DEFAULT '',
  undoes     INTEGER REFERENCES label_changes(id),
  undone_by  INTEGER REFERENCES label_changes(id),
  redoes     INTEGER REFERENCES label_changes(id),
  UNIQUE (trial_id, version)
);

CREATE TABLE models (
  id              INTEGER PRIMARY KEY,
  kind            TEXT NOT NULL CHECK (kind IN ('svm', 'rf')),
  created_at      TEXT NOT NULL,
  params_json     TEXT NOT NULL,
  training_digest TEXT NOT NULL,
  training_size   INTEGER NOT NULL,
  cv_json         TEXT NOT NULL,
  bytes           BLOB NOT NULL,
  notes           TEXT NOT NULL DEFAULT ''
);

CREATE TABLE model_training_set (
  model_id      INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  trial_id      INTEGER NOT NULL REFERENCES trials(id),
  label_version INTEGER NOT NULL,
  label         TEXT NOT NULL CHECK (label IN ('success', 'failure')),
  PRIMARY KEY (model_id, trial_id)
) WITHOUT ROWID;

CREATE TABLE predictions (
  model_id   INTEGER NOT NULL REFERENCES models(id) ON DELETE CASCADE,
  trial_id   INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  success    INTEGER NOT NULL,
  score      REAL NOT NULL,
  created_at TEXT NOT NULL,
  PRIMARY KEY (model_id, trial_id)
) WITHOUT ROWID;

CREATE VIEW trial_overview AS
  SELECT t.id, t.created_at, t.source, t.outcome, t.label, t.n, t.sum_h, t.sum_d,
         (SELECT CASE p.success WHEN 1 THEN 'success' ELSE 'failure' END
            FROM predictions p WHERE p.trial_id = t.id ORDER BY p.model_id DESC LIMIT 1) AS predicted
    FROM trials t;
)sql",
    // 1 -> 2: the live pipeline's trials (mode, model, status, pile, stage times), segments,
    // pose gating, box collisions as a candidate fate, the arm's joints, palm contacts
    R"sql(
ALTER TABLE trials ADD COLUMN mode TEXT CHECK (mode IN ('training', 'discriminator'));
ALTER TABLE trials ADD COLUMN model_id INTEGER REFERENCES models(id);
ALTER TABLE trials ADD COLUMN status TEXT NOT NULL DEFAULT 'executed'
  CHECK (status IN ('executed', 'skipped', 'nothing-to-pick'));
ALTER TABLE trials ADD COLUMN pile_seed INTEGER;
ALTER TABLE trials ADD COLUMN pile_pick INTEGER;
ALTER TABLE trials ADD COLUMN timings_json TEXT;

ALTER TABLE part_poses ADD COLUMN segment_idx INTEGER;
ALTER TABLE part_poses ADD COLUMN accepted INTEGER NOT NULL DEFAULT 1;
ALTER TABLE part_poses ADD COLUMN inlier_fraction REAL;

CREATE TABLE segments (
  trial_id   INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  idx        INTEGER NOT NULL,
  points     INTEGER NOT NULL,
  cx REAL NOT NULL, cy REAL NOT NULL, cz REAL NOT NULL,
  ex REAL NOT NULL, ey REAL NOT NULL, ez REAL NOT NULL,
  part_sized INTEGER NOT NULL,
  indices    BLOB NOT NULL,
  PRIMARY KEY (trial_id, idx)
) WITHOUT ROWID;

CREATE TABLE candidates_v2 (
  trial_id   INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  idx        INTEGER NOT NULL,
  object_idx INTEGER NOT NULL,
  grasp_idx  INTEGER NOT NULL,
  px REAL NOT NULL, py REAL NOT NULL, pz REAL NOT NULL,
  qw REAL NOT NULL, qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL,
  preshape   REAL NOT NULL,
  opening    REAL NOT NULL,
  stability  REAL NOT NULL,
  subset     INTEGER NOT NULL,
  reachable  INTEGER NOT NULL,
  fate       TEXT NOT NULL CHECK (fate IN ('chosen', 'unreachable', 'collides-with-box', 'predicted-failure', 'lower-index', 'later-subset')),
  n INTEGER, sum_h REAL, sum_d REAL, histogram BLOB, removed_as_target INTEGER,
  model_id   INTEGER REFERENCES models(id),
  predicted  INTEGER,
  score      REAL,
  joints     BLOB,
  PRIMARY KEY (trial_id, idx)
) WITHOUT ROWID;
INSERT INTO candidates_v2 SELECT *, NULL FROM candidates;
DROP TABLE candidates;
ALTER TABLE candidates_v2 RENAME TO candidates;

CREATE TABLE contacts_v2 (
  trial_id INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  idx      INTEGER NOT NULL,
  finger   INTEGER NOT NULL CHECK (finger IN (-1, 0, 1)),
  part_idx INTEGER NOT NULL,
  phase    TEXT NOT NULL CHECK (phase IN ('approach', 'closing', 'lift', 'transfer')),
  time     REAL NOT NULL,
  PRIMARY KEY (trial_id, idx)
) WITHOUT ROWID;
INSERT INTO contacts_v2 SELECT * FROM contacts;
DROP TABLE contacts;
ALTER TABLE contacts_v2 RENAME TO contacts;
)sql",
    // 2 -> 3: the listing's covering index also holds each trial's time and the model that
    // chose its grasp, for the GUI's filters by date and by model
    R"sql(
DROP INDEX trials_listing;
CREATE INDEX trials_listing ON trials(id, label, outcome, source, part_id, n, created_at, model_id);
)sql",
    // 3 -> 4: why each pick ended as it did: the cell's result kind, the target's push, slip
    // and loss, the part held instead, the first cause named from them (docs/failures.md), and
    // for replay the target's cell index, the cell's digest and the exact grasp; each contact's
    // peak force and
    // how far it moved the touched part. Trials of older schemas keep what they had: a success
    // is a success, a failure's result and cause are unknown.
    R"sql(
ALTER TABLE trials ADD COLUMN result TEXT
  CHECK (result IN ('success', 'missed', 'dropped', 'still-in-box', 'wrong-part', 'unknown'));
ALTER TABLE trials ADD COLUMN cause TEXT
  CHECK (cause IN ('none', 'pose-off', 'pushed-on-approach', 'target-pushed',
                   'neighbour-on-approach', 'neighbour-on-closing', 'slipped', 'no-hold',
                   'other-part', 'still-in-box', 'unknown'));
ALTER TABLE trials ADD COLUMN cause_text TEXT;
ALTER TABLE trials ADD COLUMN target_push REAL;
ALTER TABLE trials ADD COLUMN slip REAL;
ALTER TABLE trials ADD COLUMN slip_angle REAL;
ALTER TABLE trials ADD COLUMN lost_phase TEXT
  CHECK (lost_phase IN ('approach', 'closing', 'lift', 'transfer'));
ALTER TABLE trials ADD COLUMN lost_slip REAL;
ALTER TABLE trials ADD COLUMN held_part INTEGER;
ALTER TABLE trials ADD COLUMN target_part INTEGER;
ALTER TABLE trials ADD COLUMN cell_digest TEXT;
-- the executed grasp bit for bit (rotation matrix, translation, openings: 14 doubles), for
-- replay; the quaternion columns round it
ALTER TABLE trials ADD COLUMN grasp_exact BLOB;
UPDATE trials SET
  result = CASE outcome WHEN 'success' THEN 'success' ELSE 'unknown' END,
  cause = CASE outcome WHEN 'success' THEN 'none' ELSE 'unknown' END,
  cause_text = CASE outcome WHEN 'success' THEN 'success'
               ELSE 'recorded before the store kept causes' END
  WHERE status = 'executed';
-- the listing's covering index holds the result and cause too, for the filters by them
DROP INDEX trials_listing;
CREATE INDEX trials_listing
  ON trials(id, label, outcome, source, part_id, n, created_at, model_id, result, cause);
-- replay finds the earlier picks of a trial's pile
CREATE INDEX trials_by_pile ON trials(pile_seed);

ALTER TABLE contacts ADD COLUMN peak_force REAL;
ALTER TABLE contacts ADD COLUMN part_moved REAL;
ALTER TABLE contacts ADD COLUMN cell_part INTEGER;
)sql",
    // 4 -> 5: gradient-boosted trees ('gbt') are a model kind; SQLite cannot change a CHECK
    // constraint, so the models table is rebuilt (the store turns foreign keys off while it
    // migrates, so dropping the old table cascades nothing)
    R"sql(
CREATE TABLE models_v5 (
  id              INTEGER PRIMARY KEY,
  kind            TEXT NOT NULL CHECK (kind IN ('svm', 'rf', 'gbt')),
  created_at      TEXT NOT NULL,
  params_json     TEXT NOT NULL,
  training_digest TEXT NOT NULL,
  training_size   INTEGER NOT NULL,
  cv_json         TEXT NOT NULL,
  bytes           BLOB NOT NULL,
  notes           TEXT NOT NULL DEFAULT ''
);
INSERT INTO models_v5 (id, kind, created_at, params_json, training_digest, training_size,
                       cv_json, bytes, notes)
  SELECT id, kind, created_at, params_json, training_digest, training_size, cv_json, bytes,
         notes FROM models;
DROP TABLE models;
ALTER TABLE models_v5 RENAME TO models;
)sql",
    // 5 -> 6: the arm's force limit and collision stop: 'blocked' is a result and a first
    // cause, and each pick keeps the largest external force on the hand, how far short of the
    // grasp the hand stalled and the phase the stop tripped in. The
    // result and cause columns are dropped and added again with the wider CHECKs (SQLite
    // cannot change a CHECK), their values kept through a temporary table.
    R"sql(
CREATE TEMP TABLE pick_kinds AS SELECT id, result, cause FROM trials;
DROP INDEX trials_listing;
ALTER TABLE trials DROP COLUMN result;
ALTER TABLE trials DROP COLUMN cause;
ALTER TABLE trials ADD COLUMN result TEXT
  CHECK (result IN ('success', 'missed', 'dropped', 'still-in-box', 'wrong-part', 'blocked',
                    'unknown'));
ALTER TABLE trials ADD COLUMN cause TEXT
  CHECK (cause IN ('none', 'pose-off', 'blocked', 'pushed-on-approach', 'target-pushed',
                   'neighbour-on-approach', 'neighbour-on-closing', 'slipped', 'no-hold',
                   'other-part', 'still-in-box', 'unknown'));
UPDATE trials SET
  result = (SELECT k.result FROM pick_kinds k WHERE k.id = trials.id),
  cause = (SELECT k.cause FROM pick_kinds k WHERE k.id = trials.id);
DROP TABLE pick_kinds;
CREATE INDEX trials_listing
  ON trials(id, label, outcome, source, part_id, n, created_at, model_id, result, cause);
ALTER TABLE trials ADD COLUMN hand_force REAL;
ALTER TABLE trials ADD COLUMN approach_shortfall REAL;
ALTER TABLE trials ADD COLUMN stop_phase TEXT
  CHECK (stop_phase IN ('approach', 'closing', 'lift', 'transfer'));
)sql",
    // 6 -> 7: collection jobs that many collectors share, claiming piles through the store
    // (docs/storage.md#many-writers)
    R"sql(
CREATE TABLE jobs (
  name       TEXT PRIMARY KEY,
  settings   TEXT NOT NULL,
  piles      INTEGER NOT NULL CHECK (piles > 0),
  created_at TEXT NOT NULL
) WITHOUT ROWID;
CREATE TABLE job_piles (
  job        TEXT NOT NULL REFERENCES jobs(name) ON DELETE CASCADE,
  pile       INTEGER NOT NULL,
  state      TEXT NOT NULL DEFAULT 'pending' CHECK (state IN ('pending', 'claimed', 'done')),
  worker     TEXT,
  claims     INTEGER NOT NULL DEFAULT 0,
  expires_at REAL,
  trials     INTEGER,
  PRIMARY KEY (job, pile)
) WITHOUT ROWID;
)sql",
    // 7 -> 8: each estimated pose keeps what its gates judged, so a rejected pose says why
    R"sql(
ALTER TABLE part_poses ADD COLUMN violations REAL;
ALTER TABLE part_poses ADD COLUMN outside REAL;
ALTER TABLE part_poses ADD COLUMN rejected_by TEXT;
)sql",
    // 8 -> 9: the description of the cell each trial was made on (a remote cell's bin, gripper
    // and camera; docs/robot-cell.md)
    R"sql(
CREATE TABLE cells (
  id          INTEGER PRIMARY KEY,
  name        TEXT NOT NULL,
  simulated   INTEGER NOT NULL CHECK (simulated IN (0, 1)),
  description TEXT NOT NULL,
  created_at  TEXT NOT NULL
);
ALTER TABLE trials ADD COLUMN cell_id INTEGER;  -- a cells(id); checked on write
)sql",
    // 9 -> 10: labels as a cell's outcome sensor records them; the simulator's judgement in a
    // column of its own. A simulated trial stored before was labelled by the simulator.
    R"sql(
ALTER TABLE trials ADD COLUMN true_outcome TEXT
  CHECK (true_outcome IN ('success', 'failure', 'unknown'));
ALTER TABLE trials ADD COLUMN outcome_sensor TEXT
  CHECK (outcome_sensor IN ('truth', 'width', 'width+weight'));
ALTER TABLE trials ADD COLUMN sensed_opening REAL;
ALTER TABLE trials ADD COLUMN sensed_mass REAL;
ALTER TABLE trials ADD COLUMN sensor_margin REAL;
UPDATE trials SET true_outcome = outcome, outcome_sensor = 'truth'
  WHERE source = 'simulated' AND status = 'executed';
)sql",
    // 10 -> 11: bins picked until they ended (binpick clear): each bin's figures, each trial's
    // bin; a candidate may be excluded after failed picks on a pile they left as it was
    R"sql(
CREATE TABLE bins (
  id            INTEGER PRIMARY KEY,
  pile_seed     INTEGER,
  part_id       INTEGER REFERENCES parts(id),
  cell_id       INTEGER,  -- a cells(id); checked on write
  mode          TEXT NOT NULL CHECK (mode IN ('training', 'discriminator')),
  model_id      INTEGER REFERENCES models(id),
  parts         INTEGER,
  trials        INTEGER NOT NULL DEFAULT 0,
  picks         INTEGER NOT NULL DEFAULT 0,
  successes     INTEGER NOT NULL DEFAULT 0,
  exclusions    INTEGER NOT NULL DEFAULT 0,
  parts_left    INTEGER,
  parts_visible INTEGER,
  end_reason    TEXT CHECK (end_reason IN
                  ('empty', 'nothing-pickable', 'needs-a-person', 'pick-limit', 'interrupted')),
  cell_seconds  REAL NOT NULL DEFAULT 0,
  created_at    TEXT NOT NULL
);
ALTER TABLE trials ADD COLUMN bin_id INTEGER;  -- a bins(id); checked on write
CREATE INDEX trials_bin ON trials(bin_id, pile_pick) WHERE bin_id IS NOT NULL;
CREATE TABLE candidates_v11 (
  trial_id   INTEGER NOT NULL REFERENCES trials(id) ON DELETE CASCADE,
  idx        INTEGER NOT NULL,
  object_idx INTEGER NOT NULL,
  grasp_idx  INTEGER NOT NULL,
  px REAL NOT NULL, py REAL NOT NULL, pz REAL NOT NULL,
  qw REAL NOT NULL, qx REAL NOT NULL, qy REAL NOT NULL, qz REAL NOT NULL,
  preshape   REAL NOT NULL,
  opening    REAL NOT NULL,
  stability  REAL NOT NULL,
  subset     INTEGER NOT NULL,
  reachable  INTEGER NOT NULL,
  fate       TEXT NOT NULL CHECK (fate IN ('chosen', 'unreachable', 'collides-with-box', 'excluded', 'predicted-failure', 'lower-index', 'later-subset')),
  n INTEGER, sum_h REAL, sum_d REAL, histogram BLOB, removed_as_target INTEGER,
  model_id   INTEGER REFERENCES models(id),
  predicted  INTEGER,
  score      REAL,
  joints     BLOB,
  PRIMARY KEY (trial_id, idx)
) WITHOUT ROWID;
INSERT INTO candidates_v11 SELECT * FROM candidates;
DROP TABLE candidates;
ALTER TABLE candidates_v11 RENAME TO candidates;
)sql",
    // 11 -> 12: the part as its trials were picked (the part file's JSON: pieces, symmetry,
    // density), so that replays, failure analysis and reports need no part file
    R"sql(
ALTER TABLE parts ADD COLUMN model_json TEXT;
)sql",
    // 12 -> 13: a trial's candidates that never reached the discriminator in one compact pack
    // (storage/candidate_pack.h; docs/storage.md#candidates); the rest stay rows of candidates
    R"sql(
CREATE TABLE candidate_packs (
  trial_id INTEGER PRIMARY KEY REFERENCES trials(id) ON DELETE CASCADE,
  packed   INTEGER NOT NULL CHECK (packed > 0),
  fates    TEXT NOT NULL,   -- {"later-subset": 5120, ...}: the packed candidates by fate
  data     BLOB NOT NULL
);
)sql",
};

}  // namespace binpick::storage::internal
