-- 009_read_indexes.sql — an index for every filter the API and the web page offer, so that no
-- read scans the store: /v1/jobs and the page filter by state, kind, user, label, alpha and
-- beta; /v1/curves by kind, alpha, beta and kappa among the succeeded jobs, in id order (its
-- parameters are matched as ranges of 1e-12, which an index on the column serves).
-- jobs_by_state (state, id), jobs_by_point (kind, alpha, beta, kappa) and jobs_by_user
-- (user_id, state) exist already (007).
CREATE INDEX IF NOT EXISTS jobs_by_kind ON jobs (kind, state, id);
CREATE INDEX IF NOT EXISTS jobs_by_alpha ON jobs (alpha, beta);
CREATE INDEX IF NOT EXISTS jobs_by_beta ON jobs (beta);
CREATE INDEX IF NOT EXISTS jobs_by_kappa ON jobs (kappa);
CREATE INDEX IF NOT EXISTS jobs_by_label ON jobs (label);
CREATE INDEX IF NOT EXISTS sweeps_by_user ON sweeps (user_id, id);

PRAGMA user_version = 9;
