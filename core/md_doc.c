/* md_doc.c — MD's own keys of the simulation document (sim_doc.c builds the rest):
 *   "events"  events processed, all replicas;
 *   "md"      the box, the Enskog factor measured against Carnahan–Starling, the TC model's
 *             uses, the events per collision, the homogeneity along the run and the estimated
 *             critical box side of the shear instability (docs/DESIGN.md, "Event-driven MD"). */
#include <math.h>
#include <stdlib.h>

#include "engine.h"
#include "job.h"
#include "md.h"

static json_t *md_object(const rg_params *p, const rg_dsmc_result *res, const double *N,
                         double from, double a20_s, double *m, double *se);

int rg_md_keys(const rg_params *p, const rg_dsmc_result *res, const double *N, double from,
               json_t *doc, double *m, double *se)
{
    double a20_s = json_number_value(json_object_get(json_object_get(doc, "stationary"),
                                                     rg_quantity_name(RG_Q_A20)));
    int bad = json_object_set_new(doc, "events", json_integer((json_int_t)res->candidates));
    bad |= json_object_set_new(doc, "md", md_object(p, res, N, from, a20_s, m, se));
    return bad;
}

/* Homogeneity is lost once the coarse-grained flow carries this many times the energy of
 * independent particles, or the cell counts vary this many times more than Poisson. */
#define MD_INHOMOGENEOUS 3.0

/* The "md" object (see the top of this file). */
static json_t *md_object(const rg_params *p, const rg_dsmc_result *res, const double *N,
                         double from, double a20_s, double *m, double *se)
{
    const double box_side = rg_md_box_side(p->particles, p->packing_fraction);
    const double chi_cs = rg_md_chi_cs(p->packing_fraction);
    int S = res->samples, lo = 0;
    while (lo < S - 1 && N[lo] < from)
        lo++;
    /* N over τ_B (τ / χ_CS) across the window, on the replica-mean τ. */
    rg_dsmc_curve(res, RG_DQ_TAU, m, se);
    double dtau_b = (m[S - 1] - m[lo]) / chi_cs;
    double rate = dtau_b > 0 ? (N[S - 1] - N[lo]) / dtau_b : NAN;
    /* Homogeneity: the first grid point where either diagnostic passed the threshold. */
    double lost = NAN, flow_max = 0, dens_max = 0;
    double *f = malloc((size_t)S * sizeof *f), *dv = malloc((size_t)S * sizeof *dv);
    if (f == NULL || dv == NULL) {
        free(f), free(dv);
        return NULL;
    }
    rg_dsmc_curve(res, RG_DQ_FLOW_EXCESS, f, se);
    rg_dsmc_curve(res, RG_DQ_DENSITY_VARIANCE, dv, se);
    for (int k = 0; k < S; k++) {
        flow_max = fmax(flow_max, f[k]), dens_max = fmax(dens_max, dv[k]);
        if (isnan(lost) && (f[k] > MD_INHOMOGENEOUS || dv[k] > MD_INHOMOGENEOUS))
            lost = N[k];
    }
    free(f), free(dv);
    json_t *o = json_pack(
        "{s:f,s:f,s:f,s:o,s:o,s:I,s:f,s:I,s:f,s:{s:b,s:o,s:f,s:f,s:f,s:s}}", "packing_fraction",
        p->packing_fraction, "box_side", box_side, "chi_cs", chi_cs,
        "collision_rate_over_boltzmann", rg_json_number(rate), "expected_rate_over_boltzmann",
        rg_json_number(chi_cs * (1.0 - a20_s / 16.0)), "tc_collisions", (json_int_t)res->tc_collisions,
        "tc_fraction", (double)res->tc_collisions / fmax(1.0, (double)res->collisions), "events",
        (json_int_t)res->candidates, "events_per_collision",
        (double)res->candidates / fmax(1.0, (double)res->collisions), "homogeneity",
        "homogeneous", isnan(lost), "lost_at_N", rg_json_number(lost), "threshold", MD_INHOMOGENEOUS,
        "max_flow_energy_excess", flow_max, "max_density_variance", dens_max, "note",
        "flow_energy_excess and density_variance are about 1 in a homogeneous gas (curves); the "
        "homogeneous cooling state of a large box is unstable to clusters and vortices, and "
        "its cumulants mean nothing once they grow");
    if (o == NULL)
        return NULL;
    /* The estimated critical side of the shear instability (md.h), and a warning beyond it. */
    double lc, lc_mfp, mfp;
    rg_error lerr;
    rg_error_clear(&lerr);
    int have_lc = rg_md_critical_length(p->alpha, p->beta, p->kappa, p->packing_fraction,
                                        chi_cs, &lc, &lc_mfp, &mfp, &lerr) == RG_OK;
    json_t *lco = json_pack("{s:o,s:o,s:o,s:o,s:s}", "sigma", rg_json_number(lc), "mean_free_paths",
                            rg_json_number(lc_mfp), "mean_free_path", rg_json_number(mfp), "box_side_mean_free_paths",
                            rg_json_number(box_side / mfp), "estimate",
                            "shear mode of the HCS: L_c/lambda = (pi/2) sqrt(15 pi/mu20), mu20 "
                            "from the GS stationary state, the elastic Chapman-Enskog viscosity "
                            "(docs/DESIGN.md, \"Event-driven MD\")");
    json_t *warnings = json_array();
    int bad = lco == NULL || warnings == NULL;
    if (!bad && !have_lc)
        bad |= json_object_set_new(lco, "note", json_string(lerr.message));
    if (!bad && have_lc && box_side > lc) {
        char w[400];
        snprintf(w, sizeof w,
                 "the box (side %.4g sigma, %.3g mean free paths) is larger than the estimated "
                 "critical size L_c = %.4g sigma (%.3g mean free paths) of the shear instability "
                 "of the homogeneous cooling state: vortices and then clusters can grow, and the "
                 "averages stop describing a homogeneous gas once they do (see homogeneity)",
                 box_side, box_side / mfp, lc, lc_mfp);
        bad |= json_array_append_new(warnings, json_string(w));
    }
    if (!bad && box_side < RG_MD_MIN_BOX_MFP * mfp) {
        char w[400];
        snprintf(w, sizeof w,
                 "the box (side %.4g sigma) is only %.3g mean free paths across (less than %g): "
                 "pairs meet again through the periodic images within a few free flights, which "
                 "an unbounded gas does not do; use more particles for numbers to compare with "
                 "the Boltzmann equation (DSMC, GS)",
                 box_side, box_side / mfp, RG_MD_MIN_BOX_MFP);
        bad |= json_array_append_new(warnings, json_string(w));
    }
    bad |= json_object_set_new(o, "L_c", lco) | json_object_set_new(o, "warnings", warnings);
    if (bad) {
        json_decref(o);
        return NULL;
    }
    return o;
}
