-- 001_init.sql — the roughgas store, version 1.
-- Units: m = 1, sigma = 1. N is binary collisions per particle (each collision counted once);
-- tau is the reduced time of the paper; theta = T_r/T_t. Times of day are Unix seconds (UTC).
-- Every write a job makes (its result and its final state) is one transaction.

-- One row per distinct job: the cache. cache_key is the canonical parameters plus the engine
-- version, so submitting the same job again finds this row instead of running it again.
CREATE TABLE jobs (
    id              INTEGER PRIMARY KEY,            -- the job id of the API (/v1/jobs/{id})
    kind            TEXT NOT NULL                   -- engine: 'theory' or 'dsmc'
                    CHECK (kind IN ('theory', 'dsmc')),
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
    error_message   TEXT                            -- human message of the error
);
CREATE INDEX jobs_by_state ON jobs (state, id);
CREATE INDEX jobs_by_point ON jobs (kind, alpha, beta, kappa);

-- The full result document of a succeeded job (rg_json_dump), served by /v1/jobs/{id}/result,
-- plus its scalar figures. Rows below are the same numbers, queryable with the sqlite3 shell.
CREATE TABLE results (
    job_id          INTEGER PRIMARY KEY REFERENCES jobs (id) ON DELETE CASCADE,
    document        TEXT NOT NULL,                  -- the result document, JSON
    theta_maxwell   REAL,                           -- Maxwellian estimate of the stationary theta
    tau_slowest     REAL,                           -- -1/Re(s) of the slowest eigenvalue (theory), in N (collisions per particle)
    collisions      REAL,                           -- DSMC: binary collisions simulated in all replicas
    wall_seconds    REAL,                           -- DSMC: wall time of the run, s
    collisions_per_second REAL,                     -- DSMC: collisions / wall second
    stored_at       REAL NOT NULL                   -- Unix s
);

-- Time series of a job on its output grid in N: one row per grid point.
CREATE TABLE curves (
    job_id   INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    i        INTEGER NOT NULL,   -- index of the grid point, 0 = initial state
    N        REAL NOT NULL,      -- binary collisions per particle
    tau      REAL,               -- reduced time tau (theory), NULL when absent
    theta    REAL,               -- T_r/T_t
    a20      REAL,               -- (4/15)<c^4> - 1, translational kurtosis
    a02      REAL,               -- (4/15)<w^4> - 1, rotational kurtosis
    a11      REAL,               -- (4/9)<c^2 w^2> - 1
    a00_1    REAL,               -- (8/15)[<(c.w)^2> - <c^2 w^2>/3]
    theta_se REAL,               -- standard errors across DSMC replicas (NULL for theory)
    a20_se   REAL,
    a02_se   REAL,
    a11_se   REAL,
    a00_1_se REAL,
    T_t      REAL,               -- DSMC: translational temperature, absolute units (m = sigma = 1)
    T_r      REAL,               -- DSMC: rotational temperature, absolute units
    PRIMARY KEY (job_id, i)
) WITHOUT ROWID;

-- Stationary (hydrodynamic, HCS) values: theta, a20, a02, a11, a00_1 (and DSMC extras).
CREATE TABLE stationary (
    job_id   INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    quantity TEXT NOT NULL,      -- 'theta', 'a20', 'a02', 'a11', 'a00_1'
    value    REAL,               -- the stationary value (dimensionless)
    se       REAL,               -- its standard error (DSMC), NULL for theory
    PRIMARY KEY (job_id, quantity)
) WITHOUT ROWID;

-- Eigenvalues of the linearized GS system at the stationary point, slowest first (per collision: in 1/N, i.e. the tau rates divided by dN/dtau = 1 - a20/16).
CREATE TABLE eigenvalues (
    job_id INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    rank   INTEGER NOT NULL,     -- 0 = slowest (closest to the origin)
    re     REAL NOT NULL,        -- real part; < 0 for a stable state
    im     REAL NOT NULL,        -- imaginary part
    PRIMARY KEY (job_id, rank)
) WITHOUT ROWID;

-- Relaxation periods N_r: the N after which |(X - X_s)/X_s| < 5 % for ever.
CREATE TABLE relaxation_periods (
    job_id   INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    quantity TEXT NOT NULL,      -- 'theta', 'a20', 'a02', 'a11', 'a00_1', 'max'
    N_r      REAL,               -- collisions per particle; NULL when not reached within N_max
    PRIMARY KEY (job_id, quantity)
) WITHOUT ROWID;

-- Marginal distributions: GS curves (source 'gs') and DSMC histograms (source 'histogram').
CREATE TABLE distributions (
    job_id   INTEGER NOT NULL REFERENCES jobs (id) ON DELETE CASCADE,
    source   TEXT NOT NULL,      -- 'gs' (document "distributions") or 'histogram' (document "histograms")
    variable TEXT NOT NULL,      -- 'c' (reduced translational velocity) or 'w' (reduced angular velocity)
    i        INTEGER NOT NULL,   -- point index
    x        REAL NOT NULL,      -- c or w (dimensionless; bin centre for a histogram)
    phi      REAL,               -- phi_c(c) or phi_w(w), normalized density
    PRIMARY KEY (job_id, source, variable, i)
) WITHOUT ROWID;

-- A sweep: a grid over alpha and/or beta of otherwise equal jobs (POST /v1/sweeps).
CREATE TABLE sweeps (
    id         INTEGER PRIMARY KEY,  -- the sweep id of the API (/v1/sweeps/{id})
    kind       TEXT NOT NULL,        -- 'theory' or 'dsmc'
    body       TEXT NOT NULL,        -- the request body as given (JSON)
    points     INTEGER NOT NULL,     -- number of grid points
    created_at REAL NOT NULL         -- Unix s
);

-- The points of a sweep, each an ordinary job (shared with other sweeps through the cache).
CREATE TABLE sweep_points (
    sweep_id INTEGER NOT NULL REFERENCES sweeps (id) ON DELETE CASCADE,
    idx      INTEGER NOT NULL,       -- point index, alpha-major
    alpha    REAL NOT NULL,          -- normal restitution of the point
    beta     REAL NOT NULL,          -- tangential restitution of the point
    job_id   INTEGER NOT NULL REFERENCES jobs (id),
    PRIMARY KEY (sweep_id, idx)
) WITHOUT ROWID;
CREATE INDEX sweep_points_by_job ON sweep_points (job_id);

PRAGMA user_version = 1;
