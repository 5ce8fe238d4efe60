-- 007_kind_free.sql — the jobs table without a CHECK on kind: one last rebuild, so that a new
-- engine never needs a migration that rebuilds jobs again. The kind is validated where it is
-- made: a job's kind comes from rg_params_from_json, which accepts only the names of the engine
-- table (core/engine.c), and the store writes nothing else (rg_kind_name). A `kinds` table with a
-- foreign key was the other way; it would restate the engine table in the database and need a
-- row inserted (a migration, or seeding at start-up) for every new engine.
-- Rebuilt as 003 did (new table, copy, drop, rename, indexes), inside the migration's
-- transaction with foreign keys off, so that results, curves, sweep points and Slurm jobs that
-- reference jobs keep their rows; every column of 001–006 is kept, with its meaning.
CREATE TABLE jobs_new (
    id              INTEGER PRIMARY KEY,            -- the job id of the API (/v1/jobs/{id})
    kind            TEXT NOT NULL,                  -- engine: a name of core/engine.c's table ('theory', 'dsmc', 'md', …)
    params          TEXT NOT NULL,                  -- normalized parameters, canonical JSON (rg_params_canonical)
    engine_version  TEXT NOT NULL,                  -- version of the engine of that kind ('theory-1', …)
    cache_key       TEXT NOT NULL UNIQUE,           -- params || ' ' || engine_version
    alpha           REAL NOT NULL,                  -- normal restitution, copied from params for queries
    beta            REAL NOT NULL,                  -- tangential restitution, copied from params
    kappa           REAL NOT NULL,                  -- reduced moment of inertia 4I/(m sigma^2), copied
    state           TEXT NOT NULL DEFAULT 'queued'  -- queued → running → succeeded | failed | cancelled
                    CHECK (state IN ('queued', 'running', 'succeeded', 'failed', 'cancelled')),
    progress        REAL NOT NULL DEFAULT 0,        -- fraction done, 0..1, while running
    eta_seconds     REAL,                           -- estimated wall seconds left while running, NULL when unknown
    attempts        INTEGER NOT NULL DEFAULT 0,     -- runs started (a crash leaves one unfinished); capped at start-up
    cancel_requested INTEGER NOT NULL DEFAULT 0,    -- 1 once DELETE /v1/jobs/{id} asked a running job to stop
    created_at      REAL NOT NULL,                  -- submitted (or re-submitted after failure/cancel), Unix s
    started_at      REAL,                           -- the current/last run started, Unix s
    finished_at     REAL,                           -- reached succeeded/failed/cancelled, Unix s
    error_code      TEXT,                           -- failed/cancelled: rg_status name ('no_root', …)
    error_field     TEXT,                           -- the parameter the error concerns, '' when none
    error_message   TEXT,                           -- human message of the error
    max_seconds     REAL,                           -- the job's "max_seconds", s; NULL = the daemon's --max-job-seconds (002)
    user_id         INTEGER REFERENCES users (id) ON DELETE SET NULL, -- who first submitted it; NULL = nobody (004)
    label           TEXT,                           -- the submitter's "label"; not part of the cache key (004)
    cost_seconds    REAL,                           -- estimated core-seconds of a run, for the queue quotas (004)
    threads         INTEGER,                        -- the job's own "threads", NULL: none given (006)
    params_doc      TEXT                            -- the parameters as the documents show them; NULL: older jobs (006)
);

INSERT INTO jobs_new (id, kind, params, engine_version, cache_key, alpha, beta, kappa, state,
                      progress, eta_seconds, attempts, cancel_requested, created_at, started_at,
                      finished_at, error_code, error_field, error_message, max_seconds, user_id,
                      label, cost_seconds, threads, params_doc)
    SELECT id, kind, params, engine_version, cache_key, alpha, beta, kappa, state, progress,
           eta_seconds, attempts, cancel_requested, created_at, started_at, finished_at,
           error_code, error_field, error_message, max_seconds, user_id, label, cost_seconds,
           threads, params_doc FROM jobs;
DROP TABLE jobs;
ALTER TABLE jobs_new RENAME TO jobs;
CREATE INDEX jobs_by_state ON jobs (state, id);
CREATE INDEX jobs_by_point ON jobs (kind, alpha, beta, kappa);
CREATE INDEX jobs_by_user ON jobs (user_id, state);

PRAGMA user_version = 7;
