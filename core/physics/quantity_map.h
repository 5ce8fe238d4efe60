/* quantity_map.h — the quantity table's rows (an X-macro, as libuv's UV_ERRNO_MAP): the one list
 * of what a result document names. core/quantity.h makes the job layer's table of it (names,
 * symbols, meanings, flags); the simulations' runner (sim.h) makes the slots it records of it.
 *
 * Flags:
 *   RG_QF_STATE   one of the five that make up the state (paper Eq. 7): stationary values, N_r,
 *                 sweep tables, in this order
 *   RG_QF_SE      DSMC gives its standard error across replicas as "<name>_se"
 *   RG_QF_COLUMN  a column of the store's curves table (with "<name>_se" when also RG_QF_STATE)
 *   RG_QF_MOMENT  a curve of the document's "moments" object rather than of "curves"
 * Slot: R when the simulations' runner records the quantity at every grid point (its slot
 *   RG_DQ_<ID> of sim.h), N when it is derived (the acceptance, from the candidate counts) or
 *   only the theory gives it. */
#ifndef RG_QUANTITY_MAP_H
#define RG_QUANTITY_MAP_H

#define RG_QF_STATE 1u
#define RG_QF_SE 2u
#define RG_QF_COLUMN 4u
#define RG_QF_MOMENT 8u

/* X(ID, name, symbol, meaning, flags, slot) */
#define RG_QUANTITY_MAP(X)                                                                          \
    X(THETA, "theta", "θ", "temperature ratio T_r/T_t", RG_QF_STATE | RG_QF_SE | RG_QF_COLUMN, R)   \
    X(A20, "a20", "a₂₀", "translational kurtosis (4/15)<c⁴> − 1",                                   \
      RG_QF_STATE | RG_QF_SE | RG_QF_COLUMN, R)                                                     \
    X(A02, "a02", "a₀₂", "rotational kurtosis (4/15)<w⁴> − 1",                                      \
      RG_QF_STATE | RG_QF_SE | RG_QF_COLUMN, R)                                                     \
    X(A11, "a11", "a₁₁", "translation–rotation cumulant (4/9)<c²w²> − 1",                           \
      RG_QF_STATE | RG_QF_SE | RG_QF_COLUMN, R)                                                     \
    X(A00_1, "a00_1", "a₀₀⁽¹⁾", "orientation cumulant (8/15)[<(c·w)²> − <c²w²>/3]",                 \
      RG_QF_STATE | RG_QF_SE | RG_QF_COLUMN, R)                                                     \
    X(TAU, "tau", "τ", "reduced time ∫ν dt (dN/dτ = 1 − a20/16)", RG_QF_COLUMN, R)                  \
    X(LN_THETA, "ln_theta", "ln θ", "ln T_r/T_t for smooth spheres, where θ grows without bound",   \
      0, N)                                                                                         \
    X(T_T, "T_t", "T_t", "translational temperature, absolute (0 once it underflows a double)",     \
      RG_QF_SE | RG_QF_COLUMN, R)                                                                   \
    X(T_R, "T_r", "T_r", "rotational temperature, absolute (0 once it underflows a double)",        \
      RG_QF_SE | RG_QF_COLUMN, R)                                                                   \
    X(LN_T_T, "ln_T_t", "ln T_t", "ln of the translational temperature, at any N", RG_QF_SE, R)     \
    X(LN_T_R, "ln_T_r", "ln T_r", "ln of the rotational temperature, at any N", RG_QF_SE, R)        \
    X(ACCEPTANCE, "acceptance", "", "DSMC collisions per candidate since the previous point", 0, N) \
    X(FLOW_EXCESS, "flow_energy_excess", "", "MD homogeneity: coarse-grained flow energy over "     \
      "its value for independent particles (≈ 1 while homogeneous)", 0, R)                          \
    X(DENSITY_VARIANCE, "density_variance", "", "MD homogeneity: variance of the coarse cell "      \
      "counts over their mean (≈ 1 while homogeneous)", 0, R)                                       \
    X(C6, "c6", "<c⁶>", "sixth moment of the reduced velocity (Maxwellian 105/8)",                  \
      RG_QF_SE | RG_QF_MOMENT, R)                                                                   \
    X(W6, "w6", "<w⁶>", "sixth moment of the reduced spin (Maxwellian 105/8)",                      \
      RG_QF_SE | RG_QF_MOMENT, R)                                                                   \
    X(C8, "c8", "<c⁸>", "eighth moment of the reduced velocity (Maxwellian 945/16)",                \
      RG_QF_SE | RG_QF_MOMENT, R)                                                                   \
    X(W8, "w8", "<w⁸>", "eighth moment of the reduced spin (Maxwellian 945/16)",                    \
      RG_QF_SE | RG_QF_MOMENT, R)

#endif
