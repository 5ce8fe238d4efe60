/* sim_state.h — the exact state of one replica system (DSMC or MD) as bytes, for checkpoints.
 *
 * A state is everything that influences the system's future: after
 *   save(A) → restore into a freshly allocated B,
 * collisions, maintenance passes and measurements of B give the same bits as those of A. Only
 * buffers here (no I/O: the checkpoint file is core/checkpoint.h). Pointers are never written;
 * the caller's choices of a system are kept by a restore: the cancel flag, and for DSMC the path
 * (sys->simd: both paths compute the same bits, so a state saved on one continues on the other).
 *
 * Format (RG_SIM_STATE_FORMAT), every field little-endian, integers of the width given, doubles
 * and floats as their IEEE bits; the order is the one the field lists of dsmc_state.c and
 * md_state.c write:
 *   4-byte tag "RGDS" (DSMC) or "RGMD" (MD), u32 format, u64 n, then the engine's fields.
 * A restore reads into a system allocated for the same n (and φ for MD), checks every size,
 * count and index it reads (lists that could loop, indices out of range, a length that does not
 * end exactly at the buffer's end) and refuses anything inconsistent with RG_EINVAL and a message
 * naming what (field "state"). A refused restore leaves no partial system to run: the system's
 * fields are put back as they were before the call (its allocation, n, path, cancel flag) and
 * broken is set, so that collide does nothing; its particle arrays may have been overwritten, so
 * it must be initialised or restored again before use. */
#ifndef RG_SIM_STATE_H
#define RG_SIM_STATE_H

#include <stddef.h>

#include "dsmc.h"
#include "md.h"

/* Bumped whenever the layout of either engine's state changes. */
#define RG_SIM_STATE_FORMAT 1

/* The bytes rg_dsmc_state_save writes for the system as it is now (it changes with the length
 * of the fast list). */
size_t rg_dsmc_state_size(const rg_dsmc_system *sys);
/* Writes exactly rg_dsmc_state_size(sys) bytes into buf (RG_EINVAL when size is smaller). */
rg_status rg_dsmc_state_save(const rg_dsmc_system *sys, void *buf, size_t size, rg_error *err);
/* Restores a saved state of exactly `size` bytes into sys (allocated for the same n). */
rg_status rg_dsmc_state_restore(rg_dsmc_system *sys, const void *buf, size_t size,
                                rg_error *err);

/* The same for MD (the size changes with the number of events of the current bucket). */
size_t rg_md_state_size(const rg_md_system *sys);
rg_status rg_md_state_save(const rg_md_system *sys, void *buf, size_t size, rg_error *err);
rg_status rg_md_state_restore(rg_md_system *sys, const void *buf, size_t size, rg_error *err);

#endif
