/* quantity.h — every quantity a result document names, in one table (an X-macro, as libuv's
 * UV_ERRNO_MAP): its JSON name, the symbol a physicist writes, what it means, and where it goes.
 * The documents, the store's curve columns, the API's quantity filter, the sweep tables and the
 * benchmark programs read this table; no other list of names exists.
 *
 * Flags:
 *   RG_QF_STATE   one of the five that make up the state (paper Eq. 7): stationary values, N_r,
 *                 sweep tables, in this order
 *   RG_QF_SE      DSMC gives its standard error across replicas as "<name>_se"
 *   RG_QF_COLUMN  a column of the store's curves table (with "<name>_se" when also RG_QF_STATE)
 *   RG_QF_MOMENT  a curve of the document's "moments" object rather than of "curves"
 * Which engines give a quantity is said by their rows (engine.h, rg_engine_gives). */
#ifndef RG_QUANTITY_H
#define RG_QUANTITY_H

#include "params.h"

#define RG_QF_STATE 1u
#define RG_QF_SE 2u
#define RG_QF_COLUMN 4u
#define RG_QF_MOMENT 8u

/* X(ID, name, symbol, meaning, flags) */
#define RG_QUANTITY_MAP(X)                                                                         \
    X(THETA, "theta", "θ", "temperature ratio T_r/T_t", RG_QF_STATE | RG_QF_SE | RG_QF_COLUMN)    \
    X(A20, "a20", "a₂₀", "translational kurtosis (4/15)<c⁴> − 1",                                \
      RG_QF_STATE | RG_QF_SE | RG_QF_COLUMN)                                                       \
    X(A02, "a02", "a₀₂", "rotational kurtosis (4/15)<w⁴> − 1",                                   \
      RG_QF_STATE | RG_QF_SE | RG_QF_COLUMN)                                                       \
    X(A11, "a11", "a₁₁", "translation–rotation cumulant (4/9)<c²w²> − 1",                         \
      RG_QF_STATE | RG_QF_SE | RG_QF_COLUMN)                                                       \
    X(A00_1, "a00_1", "a₀₀⁽¹⁾", "orientation cumulant (8/15)[<(c·w)²> − <c²w²>/3]",              \
      RG_QF_STATE | RG_QF_SE | RG_QF_COLUMN)                                                       \
    X(TAU, "tau", "τ", "reduced time ∫ν dt (dN/dτ = 1 − a20/16)", RG_QF_COLUMN)                   \
    X(LN_THETA, "ln_theta", "ln θ", "ln T_r/T_t for smooth spheres, where θ grows without bound", \
      0)                                                                                           \
    X(T_T, "T_t", "T_t", "translational temperature, absolute (0 once it underflows a double)",   \
      RG_QF_SE | RG_QF_COLUMN)                                                                     \
    X(T_R, "T_r", "T_r", "rotational temperature, absolute (0 once it underflows a double)",      \
      RG_QF_SE | RG_QF_COLUMN)                                                                     \
    X(LN_T_T, "ln_T_t", "ln T_t", "ln of the translational temperature, at any N", RG_QF_SE)      \
    X(LN_T_R, "ln_T_r", "ln T_r", "ln of the rotational temperature, at any N", RG_QF_SE)         \
    X(ACCEPTANCE, "acceptance", "", "DSMC collisions per candidate since the previous point", 0)  \
    X(FLOW_EXCESS, "flow_energy_excess", "", "MD homogeneity: coarse-grained flow energy over "  \
      "its value for independent particles (≈ 1 while homogeneous)", 0)                           \
    X(DENSITY_VARIANCE, "density_variance", "", "MD homogeneity: variance of the coarse cell "    \
      "counts over their mean (≈ 1 while homogeneous)", 0)                                         \
    X(C6, "c6", "<c⁶>", "sixth moment of the reduced velocity (Maxwellian 105/8)",                \
      RG_QF_SE | RG_QF_MOMENT)                                                                     \
    X(W6, "w6", "<w⁶>", "sixth moment of the reduced spin (Maxwellian 105/8)",                    \
      RG_QF_SE | RG_QF_MOMENT)                                                                     \
    X(C8, "c8", "<c⁸>", "eighth moment of the reduced velocity (Maxwellian 945/16)",              \
      RG_QF_SE | RG_QF_MOMENT)                                                                     \
    X(W8, "w8", "<w⁸>", "eighth moment of the reduced spin (Maxwellian 945/16)",                  \
      RG_QF_SE | RG_QF_MOMENT)

typedef enum {
#define RG_Q_ENUM(id, name, symbol, meaning, flags) RG_Q_##id,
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
