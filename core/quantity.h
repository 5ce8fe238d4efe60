/* quantity.h — every quantity a result document names, in one table (an X-macro, as libuv's
 * UV_ERRNO_MAP): its JSON name, the symbol a physicist writes, what it means, and where it goes.
 * The documents, the store's curve columns, the API's quantity filter, the sweep tables and the
 * benchmark programs read this table; no other list of names exists.
 *
 * The table itself is core/physics/quantity_map.h (the runner records from it too).
 * Which engines give a quantity is said by their rows (engine.h, rg_engine_gives). */
#ifndef RG_QUANTITY_H
#define RG_QUANTITY_H

#include "params.h"

#include "quantity_map.h"

typedef enum {
#define RG_Q_ENUM(id, name, symbol, meaning, flags, slot) RG_Q_##id,
    RG_QUANTITY_MAP(RG_Q_ENUM)
#undef RG_Q_ENUM
        RG_NQUANTITIES
} rg_quantity;

/* The state's quantities are the first RG_NSTATE rows, in the order of rg_gs_state. */
#define RG_NSTATE 5

typedef struct {
    const char *name, *symbol, *meaning;
    unsigned flags;
} rg_quantity_info;

extern const rg_quantity_info rg_quantities[RG_NQUANTITIES];

static inline const char *rg_quantity_name(rg_quantity q)
{
    return rg_quantities[q].name;
}

/* The quantity of a name (exact match), or -1. */
int rg_quantity_from_name(const char *name);

/* Writes the names of the quantities with all the given flags (0: all), comma-separated, into
 * buf (for messages: "theta, a20, …"). */
void rg_quantity_list(unsigned flags, char *buf, size_t size);

#endif
