-- 003_md.sql — event-driven MD jobs (kind 'md').
-- SQLite cannot change a CHECK constraint in place: the jobs table is rebuilt the documented way
-- (new table, copy, drop, rename, indexes), inside the migration's transaction, with foreign
-- keys off (the store turns them off around every migration and checks them before committing),
-- so that the results, curves and sweep points that reference jobs keep their rows.
CREATE TABLE jobs_new (
    id              INTEGER PRIMARY KEY,            -- the job id of the API (/v1/jobs/{id})
    kind            TEXT NOT NULL                   -- engine: 'theory', 'dsmc' or 'md' (engine.c)
                    CHECK (kind IN ('theory', 'dsmc', 'md')),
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
    max_seconds     REAL                            -- the job's "max_seconds", s; NULL = the daemon's --max-job-seconds (002)
);

INSERT INTO jobs_new (id, kind, params, engine_version, cache_key, alpha, beta, kappa, state,
                      progress, eta_seconds, attempts, cancel_requested, created_at, started_at,
                      finished_at, error_code, error_field, error_message, max_seconds)
    SELECT id, kind, params, engine_version, cache_key, alpha, beta, kappa, state, progress,
           eta_seconds, attempts, cancel_requested, created_at, started_at, finished_at,
           error_code, error_field, error_message, max_seconds FROM jobs;
DROP TABLE jobs;
ALTER TABLE jobs_new RENAME TO jobs;
CREATE INDEX jobs_by_state ON jobs (state, id);
CREATE INDEX jobs_by_point ON jobs (kind, alpha, beta, kappa);

PRAGMA user_version = 3;
