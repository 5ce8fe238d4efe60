-- 002_max_seconds.sql — the wall-time budget of a job.
-- Not part of the cache key (it bounds a run, not its numbers): a job that failed with
-- 'time_limit' and is submitted again with a larger budget runs again with the new one.
ALTER TABLE jobs ADD COLUMN max_seconds REAL;   -- the job's "max_seconds", s; NULL = the daemon's --max-job-seconds

PRAGMA user_version = 2;
