/* reproduce.h — `roughgas reproduce`: the paper's checkable statements, each with this project's
 * GS, DSMC and MD numbers and a verdict, in report.html, report.md and claims.json.
 *   reproduce.c          the command: the size table, the options, the driver
 *   reproduce_jobs.c     the jobs: run here (like `run --local`) or through the daemon's cache
 *   reproduce_judge.c    numbers taken from stored documents, and the verdict rule
 *   reproduce_claims.c   the 19 statements and how each is checked (claims 1-10)
 *   reproduce_claims2.c  claims 11-19
 *   reproduce_a02.c      the a02 question
 *   reproduce_figures.c  the report's figures (gnuplot, through the figure helpers)
 *   reproduce_report.c   report.md, report.html (figures inline) and claims.json */
#ifndef RG_CLIENT_REPRODUCE_H
#define RG_CLIENT_REPRODUCE_H

#include <jansson.h>

#include "cli.h"
#include "client.h"
#include "quantity.h"

/* The command table's row (main.c). */
int rg_client_reproduce(const rg_cli_args *a, const rg_client_globals *g);
void rg_client_reproduce_help(FILE *f); /* the size table */

/* One size of the reproduction: every job's size comes from one row (reproduce.c's table). */
typedef struct {
    const char *name;
    long long dsmc_particles;
    int dsmc_replicas;
    long long md_particles;
    int md_replicas;
    double md_phi[2];   /* the two MD densities */
    double nmax_factor; /* stationary runs: N_max = factor x the GS N_r, within [min, cap] */
    double nmax_min, nmax_cap;
    double evo_nmax;    /* Fig. 1's runs */
    int seeds;          /* single-replica runs of the a02 question */
    /* The precision fields of the DSMC stationary runs (a JSON fragment: resolve N_r, a02's
     * target se, the replica cap; replicas is then the first batch). */
    const char *precision;
    const char *estimate; /* the wall time on two cores, said in the help and the report */
} rp_size;

extern const rp_size rp_sizes[];
const rp_size *rp_size_named(const char *name);

/* ---- jobs (reproduce_jobs.c) */
typedef struct {
    char *canon;   /* the canonical parameters: the cache key, and the name of a local job */
    json_t *params; /* the same as JSON */
    long long id;  /* the daemon's job id (0: run here) */
    json_t *doc;   /* the result document once it ran (NULL: not yet, or failed) */
    char error[240];
} rp_job;

typedef struct {
    rp_job **jobs;
    int n, cap;
    int planning; /* 1: rp_job_get only records what is needed */
    rg_conn *conn; /* NULL: every job runs in this process */
    int failed;
} rp_runner;

/* The job of a body (printf-style JSON text), recorded the first time it is asked for; its doc
 * is NULL while planning and when it failed. NULL only when the body is refused (said). */
rp_job *rp_job_get(rp_runner *r, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* Runs (or submits, then waits for) every recorded job that has no document yet. */
int rp_runner_execute(rp_runner *r);
void rp_runner_free(rp_runner *r);
/* {"job": id} or {"params": canonical} plus "kind" and the sizes behind it (with a precision
 * job's replicas and batches as run). */
json_t *rp_job_ref(const rp_job *j);

/* ---- the report's state (reproduce.c) */
typedef struct {
    const rp_size *size;
    rp_runner run;
    const char *out;
    json_t *claims;  /* array of claim objects */
    json_t *a02;     /* the a02 question's section */
    json_t *figures; /* array of {"name","title","file","note"} */
} rp_ctx;

/* ---- the jobs the claims share (reproduce_claims.c) */
double rp_gs_nr(double alpha, double beta); /* the GS N_r of the state (100 when none) */
rp_job *rp_gs(rp_ctx *c, double alpha, double beta);
rp_job *rp_gs_curves(rp_ctx *c, double alpha, double beta, double nmax, int samples,
                     const char *spacing);
/* A stationary run (linear grid, N_max from the size's rule): kind "dsmc" or "md" (phi). */
rp_job *rp_sim(rp_ctx *c, const char *kind, double alpha, double beta, double phi);
double rp_sim_nmax(const rp_ctx *c, double alpha, double beta);
/* Fig. 1's run at (0.7, -0.575) (log grid). */
rp_job *rp_evo(rp_ctx *c, const char *kind, double phi);
/* Fig. 4's runs at (0.9, −0.75): DSMC, MD at the two densities. */
void rp_fig4_runs(rp_ctx *c, rp_job *s[3]);
/* The Maxwellian marginal 4/√π x² e^{−x²}. */
double rp_maxwell(double x);
/* A single-replica DSMC run for the a02 question. */
rp_job *rp_single(rp_ctx *c, double alpha, double beta, long long particles, double theta0,
                  int seed);

/* The β grids of the sweeps: Fig. 3's through the paper's β_max, per α (index 0: 0.9). */
extern const double rp_alphas[2];
int rp_beta_grid(int ia, const double **betas);
extern const double rp_peak_beta[2]; /* the paper's β_max: −0.78, −0.58 */
extern const double rp_inset_alphas[];
extern const int rp_ninset;

/* ---- numbers and verdicts (reproduce_judge.c) */
/* A number of a stored document: doc at a dotted path ("stationary.a02"), its se at se_path
 * (NULL: none), with the job's reference; an N_r of a noise-limited quantity has no value but
 * "noise_limited": true and its relative noise. label says what it is. */
json_t *rp_num(const rp_job *j, const char *label, const char *path, const char *se_path);
/* A number computed here from stored numbers (inputs: an array, taken). */
json_t *rp_derived(const char *label, double value, double se, const char *how, json_t *inputs);
/* The value and se of a number object (NaN when absent or noise-limited). */
double rp_val(const json_t *num);
double rp_se(const json_t *num);
/* doc's number at a dotted path, NaN when none. */
double rp_doc_num(const json_t *doc, const char *path);

/* The verdict of x ± se against a target within a tolerance: reproduced when the 2-se interval
 * lies within target ± tol, differs when it lies outside, else not resolved (with the factor by
 * which particles x replicas must grow to decide). */
typedef struct {
    int v; /* RP_REPRODUCED, RP_DIFFERS, RP_NOT_RESOLVED */
    double z, rel, grow;
} rp_verdict;
enum { RP_REPRODUCED, RP_DIFFERS, RP_NOT_RESOLVED };
rp_verdict rp_judge(double x, double se, double target, double tol);
const char *rp_verdict_name(int v);
/* The worse of two verdicts (differs > not resolved > reproduced). */
int rp_worse(int a, int b);

/* One claim's record into c->claims: its numbers (arrays gs, dsmc, md: taken), the paper's
 * number (NaN: none) and text, the verdict with what it rests on. */
typedef struct {
    json_t *gs, *dsmc, *md;
    double paper;
    const char *paper_text;
    int verdict;
    double z, rel; /* for differs (NaN: not one number) */
    double grow;   /* not resolved: how much particles x replicas must grow (NaN: unknown) */
    int longer;    /* not resolved (also) because a run is too short or has no number yet */
    char detail[1200];
    char resolve[300];
} rp_claim_out;
void rp_claim_init(rp_claim_out *o);
void rp_claim_add(rp_ctx *c, int id, rp_claim_out *o);
/* Appends to o->detail (printf-style). */
void rp_say(rp_claim_out *o, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
/* "what at (a, b)" into buf, for a number's label. */
const char *rp_at(char *buf, size_t n, const char *what, double a, double b);
/* The name of the state's quantity q ("theta", "a20", "a02", "a11", "a00_1"). */
static inline const char *rp_state(int q)
{
    return rg_quantity_name((rg_quantity)q);
}
/* "x ± se" of a number object (or "noise-limited (noise r of X_s)", "—") into buf. */
const char *rp_fmt(char *buf, size_t size, const json_t *num);
/* Folds one sub-verdict into o (the worst wins; z and rel of the worst kept). */
void rp_fold(rp_claim_out *o, rp_verdict v);

/* Appends num to arr and returns it (borrowed: arr holds it). */
json_t *rp_push(json_t *arr, json_t *num);
/* A simulated N_r of quantity q (or "max_resolved"): NaN when noise-limited, null, or when the
 * run is too short for its window to start past twice the GS N_r. */
double rp_sim_nr(const rp_job *j, const char *q);
/* Whether a run's averaging window starts past twice the GS N_r (the run is long enough). */
int rp_long_enough(const rp_job *j);
/* Sub-verdicts: a condition known to hold or not; x > 0 beyond 2 se; lo <= r <= hi (NaN: not
 * resolved). */
rp_verdict rp_bool(int ok);
rp_verdict rp_positive(double x, double se);
rp_verdict rp_within(double r, double lo, double hi);
/* v, but not resolved when run j is too short for a stationary window (rp_long_enough). */
rp_verdict rp_on(const rp_job *j, rp_verdict v);

/* The statements (reproduce_claims.c): id 1..19. */
typedef struct {
    int id;
    const char *where, *statement;
    void (*check)(rp_ctx *c, rp_claim_out *o);
    const char *sizes; /* which runs of the size table it uses */
} rp_claim;
extern const rp_claim rp_claims[];
extern const int rp_nclaims;
/* The checks, in two files. */
void rp_check_1(rp_ctx *c, rp_claim_out *o);
void rp_check_2(rp_ctx *c, rp_claim_out *o);
void rp_check_3(rp_ctx *c, rp_claim_out *o);
void rp_check_4(rp_ctx *c, rp_claim_out *o);
void rp_check_5(rp_ctx *c, rp_claim_out *o);
void rp_check_6(rp_ctx *c, rp_claim_out *o);
void rp_check_7(rp_ctx *c, rp_claim_out *o);
void rp_check_8(rp_ctx *c, rp_claim_out *o);
void rp_check_9(rp_ctx *c, rp_claim_out *o);
void rp_check_10(rp_ctx *c, rp_claim_out *o);
void rp_check_11(rp_ctx *c, rp_claim_out *o);
void rp_check_12(rp_ctx *c, rp_claim_out *o);
void rp_check_13(rp_ctx *c, rp_claim_out *o);
void rp_check_14(rp_ctx *c, rp_claim_out *o);
void rp_check_15(rp_ctx *c, rp_claim_out *o);
void rp_check_16(rp_ctx *c, rp_claim_out *o);
void rp_check_17(rp_ctx *c, rp_claim_out *o);
void rp_check_18(rp_ctx *c, rp_claim_out *o);
void rp_check_19(rp_ctx *c, rp_claim_out *o);
/* The a02 question (reproduce_claims2.c): c->a02. */
void rp_a02_question(rp_ctx *c);

/* ---- output */
int rp_figures(rp_ctx *c);                 /* reproduce_figures.c: PNGs into c->out */
int rp_write_reports(rp_ctx *c);           /* reproduce_report.c */

#endif
