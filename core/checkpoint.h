/* checkpoint.h — a running job's checkpoint file: written atomically, read back only when it is
 * whole, of this engine version and of the job's parameters.
 *
 * File format 1 (integers little-endian):
 *   magic     8 bytes "RGCKPT\r\n" (a text-mode copy or another kind of file fails here)
 *   format    u32 RG_CHECKPOINT_FORMAT
 *   version   u32 length (≤ RG_CHECKPOINT_VERSION_MAX), then the engine version's bytes
 *   params    64 hex digits: SHA-256 of the job's canonical parameters (rg_params_canonical)
 *   length    u64 payload bytes
 *   payload   the caller's bytes (replica states from sim_state.h, the runner's arrays …)
 *   checksum  64 hex digits: SHA-256 of every byte before it
 * The hashes are SHA-256 (GnuTLS, as the daemon's token hashes). This is the job layer's file
 * format: the daemon's workers write it into their state directory, `roughgas run --local`
 * under the Slurm executor into the spool. A write goes to a temporary file in the same directory,
 * is fsync'ed, renamed over the path and the directory fsync'ed: a crash leaves the old
 * checkpoint or the new one, never a mixture. A read refuses, each with its own reason and
 * message, a file that is truncated, corrupt (any byte changed: the checksum), not a checkpoint,
 * of another file format, another engine version or other parameters: the caller then starts
 * the job from zero rather than resume from a state that would give another result. */
#ifndef RG_CHECKPOINT_H
#define RG_CHECKPOINT_H

#include <stddef.h>

#include "params.h"
#include "rg_error.h"

#define RG_CHECKPOINT_FORMAT 1
#define RG_CHECKPOINT_VERSION_MAX 255

/* Why a read failed (RG_CKPT_OK when it did not). */
typedef enum {
    RG_CKPT_OK,
    RG_CKPT_ABSENT,         /* no file: nothing to resume (not an error for the caller) */
    RG_CKPT_IO,             /* the file could not be read (or written) */
    RG_CKPT_NOT_CHECKPOINT, /* the magic is wrong */
    RG_CKPT_FORMAT,         /* a file format this build does not read */
    RG_CKPT_TRUNCATED,      /* shorter than its header says */
    RG_CKPT_CORRUPT,        /* longer than its header says, or the checksum differs */
    RG_CKPT_VERSION,        /* written by another engine version */
    RG_CKPT_PARAMS          /* written for other parameters */
} rg_ckpt_problem;

/* A stable name of a reason ("truncated", "corrupt", …) for log lines. */
const char *rg_ckpt_problem_name(rg_ckpt_problem p);

/* A piece of the payload: the payload is the pieces one after the other (no copy is made). */
typedef struct {
    const void *data;
    size_t len;
} rg_ckpt_piece;

/* Writes the checkpoint at path atomically. RG_EINTERNAL naming "checkpoint" (with errno's
 * text) when the file cannot be written; the old file, if any, is then left as it was. */
rg_status rg_checkpoint_write(const char *path, const char *engine_version,
                              const char *params_canonical, const rg_ckpt_piece *pieces,
                              int npieces, rg_error *err);

/* Reads the checkpoint at path: on RG_OK *payload (malloc'd, the caller frees it) holds its
 * *len bytes, or is NULL with *why RG_CKPT_ABSENT when there is no file (nothing to resume).
 * Otherwise *payload is NULL, *why (when not NULL) says why and err has the log line:
 * RG_EINVAL (field "checkpoint") when the file is refused, RG_EINTERNAL / RG_ENOMEM when it
 * cannot be read. */
rg_status rg_checkpoint_read(const char *path, const char *engine_version,
                             const char *params_canonical, void **payload, size_t *len,
                             rg_ckpt_problem *why, rg_error *err);

/* Removes the checkpoint at path (and nothing when there is none): after the job's result is
 * stored, or when a checkpoint was refused. */
rg_status rg_checkpoint_remove(const char *path, rg_error *err);

/* A running job's checkpoints, what the daemon's workers and `roughgas run --local` share:
 * the file, the job's engine version and canonical parameters, the interval and the last save.
 * begin reads what an earlier run of the job left (resume, resume_len: the payload for the
 * engine's hooks); due says the interval has passed since the start or the last save; save
 * writes the engine's state; end frees and, with remove set, deletes the file. */
typedef struct {
    char path[4096];
    const char *version;
    char *canon;       /* rg_params_canonical of the job (owned) */
    double every;      /* seconds between saves; 0: none */
    double last;       /* CLOCK_MONOTONIC seconds of the start or the last save */
    void *resume;      /* the payload read at begin, or NULL (owned) */
    size_t resume_len;
    size_t saved_len;  /* the bytes of the last save (0: none yet) */
} rg_ckpt_session;

/* Sets c up for job p's checkpoint at path. RG_OK with c->resume the payload to resume from, or
 * NULL when there is no file; RG_EINVAL when a file was refused (err: the log line, naming the
 * reason), the file then removed and the job starts from zero; RG_EINTERNAL / RG_ENOMEM when it
 * could not be read (err says why; the job starts from zero). In every case c is usable. */
rg_status rg_ckpt_begin(rg_ckpt_session *c, const char *path, const rg_params *p, double every,
                        rg_error *err);
/* Whether the interval has passed since the start or the last save (never with every 0). */
int rg_ckpt_due(const rg_ckpt_session *c);
/* Writes state as the job's checkpoint (rg_checkpoint_write) and restarts the interval. */
rg_status rg_ckpt_save(rg_ckpt_session *c, const void *state, size_t len, rg_error *err);
/* Frees c; removes the file when remove is set (the job ended, or its state was refused). */
void rg_ckpt_end(rg_ckpt_session *c, int remove);

#endif
