-- 011_packed_theory.sql — theory results stored packed (server/store_packed.c).
-- A theory job's results row holds in `document` the document without its numbers (each curve
-- array replaced by its length, "distributions" by null) and in `packed` the curves' doubles
-- (exact, little-endian) and the stationary a20, a02 from which the GS distributions are
-- rebuilt; such a job has no curves or distributions rows (its stationary, eigenvalues and
-- relaxation_periods rows stay). The API serves the document rebuilt, byte for byte the one
-- computed. Rows of older databases keep their whole document (packed NULL) and are read as
-- before: nothing is converted.
-- A packed job's stored_bytes (migration 010) counts its skeleton and its blob.
ALTER TABLE results ADD COLUMN packed BLOB;   -- NULL: `document` is the whole document

PRAGMA user_version = 11;
