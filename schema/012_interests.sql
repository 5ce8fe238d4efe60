-- 012_interests.sql — shared jobs are shared interests. Each user who submits a job (or hits the
-- cache for it) holds an interest in it, with their own labels: one row per label, and one row
-- with a NULL label for an interest without any. user_id NULL: nobody (a daemon without
-- accounts). A cancel withdraws the caller's rows while another user holds some; else the job
-- stops, keeping them. The job's
-- user_id and label columns keep meaning its first submitter and their label.
-- holder_id: the user whose quotas the job counts against, the earliest interest still held
-- (kept by the store whenever interests change); NULL when no user holds one.
CREATE TABLE job_interests (
    job_id     INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    user_id    INTEGER REFERENCES users (id) ON DELETE CASCADE,
    label      TEXT,
    created_at REAL NOT NULL
);
CREATE UNIQUE INDEX job_interests_one ON job_interests (job_id, coalesce(user_id, 0), coalesce(label, ''));
CREATE INDEX job_interests_by_user ON job_interests (user_id, job_id);
CREATE INDEX job_interests_by_label ON job_interests (label, job_id);
CREATE TABLE sweep_interests (
    sweep_id   INTEGER NOT NULL REFERENCES sweeps (id) ON DELETE CASCADE,
    user_id    INTEGER REFERENCES users (id) ON DELETE CASCADE,
    label      TEXT,
    created_at REAL NOT NULL
);
CREATE UNIQUE INDEX sweep_interests_one ON sweep_interests (sweep_id, coalesce(user_id, 0), coalesce(label, ''));
CREATE INDEX sweep_interests_by_user ON sweep_interests (user_id, sweep_id);
CREATE INDEX sweep_interests_by_label ON sweep_interests (label, sweep_id);
-- Today's jobs and sweeps: their submitter's interest, with their label (a stopped job, or one
-- whose stop is pending, keeps it too: a record of whose it was).
INSERT INTO job_interests (job_id, user_id, label, created_at)
  SELECT id, user_id, label, created_at FROM jobs;
INSERT INTO sweep_interests (sweep_id, user_id, label, created_at)
  SELECT id, user_id, label, created_at FROM sweeps;
ALTER TABLE jobs ADD COLUMN holder_id INTEGER REFERENCES users (id) ON DELETE SET NULL;
UPDATE jobs SET holder_id = user_id;
CREATE INDEX jobs_by_holder ON jobs (holder_id, state);

PRAGMA user_version = 12;
