-- 008_physics_key.sql — the cache for precision targets. physics_key: rg_params_physics_key of
-- a DSMC or MD job (its canonical parameters without replicas, target_se, resolve and
-- max_replicas), set at submission; NULL for theory jobs and the jobs of older databases, which
-- precision lookups then do not find. A request with precision targets whose key has no row is
-- answered by a succeeded job of the same physics key and engine version whose document already
-- meets the targets (rg_precision_met reads its reached standard errors and noise-limited list
-- from the stored document), instead of being computed again.
ALTER TABLE jobs ADD COLUMN physics_key TEXT;
CREATE INDEX jobs_physics_key ON jobs (physics_key) WHERE physics_key IS NOT NULL;

PRAGMA user_version = 8;
