-- 010: the bytes a job's result takes in the store, per user (the --user-storage quota).
-- stored_bytes: what the job's rows hold, measured when its result is stored (the document's
-- length plus 9 bytes for each value of the rows derived from it); estimated_bytes: what the
-- submission expected them to take (charged while the job is queued or running).
ALTER TABLE jobs ADD COLUMN stored_bytes INTEGER NOT NULL DEFAULT 0;
ALTER TABLE jobs ADD COLUMN estimated_bytes INTEGER NOT NULL DEFAULT 0;
-- Results stored before this migration: twice their document, about what their rows add.
UPDATE jobs SET stored_bytes = 2 * (SELECT length(document) FROM results WHERE job_id = jobs.id)
  WHERE id IN (SELECT job_id FROM results);

PRAGMA user_version = 10;
