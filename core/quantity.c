/* quantity.c — the quantity table: see quantity.h. */
#include "quantity.h"

#include <stdio.h>
#include <string.h>

const rg_quantity_info rg_quantities[RG_NQUANTITIES] = {
#define RG_Q_ROW(id, name, symbol, meaning, flags, slot) {name, symbol, meaning, flags},
    RG_QUANTITY_MAP(RG_Q_ROW)
#undef RG_Q_ROW
};

_Static_assert(RG_Q_THETA == 0 && RG_Q_A20 == 1 && RG_Q_A02 == 2 && RG_Q_A11 == 3 &&
                   RG_Q_A00_1 == 4 && RG_Q_A00_1 + 1 == RG_NSTATE,
               "the state's quantities come first, in the order of rg_gs_state");

int rg_quantity_from_name(const char *name)
{
    for (int q = 0; q < RG_NQUANTITIES; q++)
        if (strcmp(rg_quantities[q].name, name) == 0)
            return q;
    return -1;
}

void rg_quantity_list(unsigned flags, char *buf, size_t size)
{
    size_t len = 0;
    buf[0] = '\0';
    for (int q = 0; q < RG_NQUANTITIES && len < size; q++)
        if ((rg_quantities[q].flags & flags) == flags) {
            int n = snprintf(buf + len, size - len, "%s%s", len ? ", " : "", rg_quantities[q].name);
            if (n < 0)
                break;
            len += (size_t)n;
        }
}
