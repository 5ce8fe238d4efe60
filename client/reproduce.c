/* reproduce.c — `roughgas reproduce [--server URL] [--size quick|paper|full] [--out DIR]`: runs
 * everything the paper's 19 checkable statements need (in this process, or through the daemon's
 * cache with a daemon), and writes report.html, report.md and claims.json (reproduce.h lists
 * the files). The checks ask for their jobs twice: once to record them (the plan: every job is
 * submitted before any is waited for), once to read the stored documents and judge. */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "gs.h"
#include "reproduce.h"

/* The sizes, in one place: every run of every claim takes its size from its row (the report
 * prints the table, and each claim names the runs it uses). */
const rp_size rp_sizes[] = {
    {"quick", 400, 2, 256, 2, {0.005, 0.02}, 3, 10, 14, 10, 4,
     ",\"resolve\":[\"N_r\"],\"max_replicas\":4",
     "well under a minute: tiny runs, for the test; most verdicts are not_resolved"},
    {"paper", 100000, 8, 8000, 8, {0.005, 0.02}, 3, 60, 3200, 200, 8,
     ",\"resolve\":[\"N_r\"],\"target_se\":{\"a02\":0.02},\"max_replicas\":32",
     "about 1-2 h on two quiet cores (DSMC at the first batch about 15 min, up to 4 x that with "
     "the precision batches; MD about 15 min; the a02 question about 15 min); more when loaded"},
    {"full", 200000, 16, 32000, 8, {0.005, 0.02}, 4, 80, 4200, 400, 16,
     ",\"resolve\":[\"N_r\"],\"target_se\":{\"a02\":0.01},\"max_replicas\":64",
     "about 8-16 h on two cores"},
    {NULL, 0, 0, 0, 0, {0, 0}, 0, 0, 0, 0, 0, NULL, NULL},
};

const rp_size *rp_size_named(const char *name)
{
    for (const rp_size *s = rp_sizes; s->name; s++)
        if (strcmp(s->name, name) == 0)
            return s;
    return NULL;
}

/* ---- the grids */

const double rp_alphas[2] = {0.9, 0.7};
const double rp_peak_beta[2] = {-0.78, -0.58};
/* Fig. 3's β through the paper's β_max points (−0.78 at α = 0.9, −0.58 at α = 0.7), 0.03
 * apart around them. */
static const double BETAS_09[] = {-0.9, -0.84, -0.81, -0.78, -0.75, -0.72, -0.6,
                                  -0.5, -0.25, 0,     0.25,  0.5,   0.75,  1};
static const double BETAS_07[] = {-0.9, -0.75, -0.64, -0.61, -0.58, -0.55, -0.52,
                                  -0.4, -0.25, 0,     0.25,  0.5,   0.75,  1};
const double rp_inset_alphas[] = {0, 0.3, 0.5, 0.7, 0.9, 1};
const int rp_ninset = (int)(sizeof rp_inset_alphas / sizeof *rp_inset_alphas);

int rp_beta_grid(int ia, const double **betas)
{
    *betas = ia == 0 ? BETAS_09 : BETAS_07;
    return ia == 0 ? (int)(sizeof BETAS_09 / sizeof *BETAS_09)
                   : (int)(sizeof BETAS_07 / sizeof *BETAS_07);
}

/* ---- the jobs the claims share */

double rp_gs_nr(double alpha, double beta)
{
    rg_gs_relaxation gr;
    double ts;
    rg_error err;
    if (rg_gs_relaxation_periods(alpha, beta, 0.4, 1.0, &gr, &ts, &err) != RG_OK ||
        !isfinite(gr.max))
        return 100;
    return gr.max;
}

rp_job *rp_gs(rp_ctx *c, double alpha, double beta)
{
    return rp_job_get(&c->run,
                      "{\"kind\":\"theory\",\"alpha\":%.17g,\"beta\":%.17g,\"collisions\":10,"
                      "\"samples\":2}",
                      alpha, beta);
}

rp_job *rp_gs_curves(rp_ctx *c, double alpha, double beta, double nmax, int samples,
                     const char *spacing)
{
    return rp_job_get(&c->run,
                      "{\"kind\":\"theory\",\"alpha\":%.17g,\"beta\":%.17g,\"collisions\":%.17g,"
                      "\"samples\":%d,\"spacing\":\"%s\"}",
                      alpha, beta, nmax, samples, spacing);
}

double rp_sim_nmax(const rp_ctx *c, double alpha, double beta)
{
    const rp_size *s = c->size;
    return ceil(fmin(s->nmax_cap, fmax(s->nmax_min, s->nmax_factor * rp_gs_nr(alpha, beta))));
}

/* A linear grid of about one point per collision per particle, at most 601 points. */
static int sim_samples(double nmax)
{
    return (int)fmin(601, nmax + 1);
}

rp_job *rp_sim(rp_ctx *c, const char *kind, double alpha, double beta, double phi)
{
    const rp_size *s = c->size;
    int md = strcmp(kind, "md") == 0;
    double nmax = rp_sim_nmax(c, alpha, beta);
    char extra[256] = "";
    /* (DSMC asks for a resolved N_r and a02's error; MD, slower by 30, keeps its size) */
    if (md)
        snprintf(extra, sizeof extra, ",\"packing_fraction\":%.17g", phi);
    else
        snprintf(extra, sizeof extra, "%s", s->precision);
    return rp_job_get(&c->run,
                      "{\"kind\":\"%s\",\"alpha\":%.17g,\"beta\":%.17g,\"particles\":%lld,"
                      "\"replicas\":%d,\"collisions\":%.17g,\"samples\":%d,\"spacing\":\"linear\","
                      "\"seed\":1%s}",
                      kind, alpha, beta, md ? s->md_particles : s->dsmc_particles,
                      md ? s->md_replicas : s->dsmc_replicas, nmax, sim_samples(nmax), extra);
}

rp_job *rp_evo(rp_ctx *c, const char *kind, double phi)
{
    const rp_size *s = c->size;
    int md = strcmp(kind, "md") == 0;
    char extra[64] = "";
    if (md)
        snprintf(extra, sizeof extra, ",\"packing_fraction\":%.17g", phi);
    return rp_job_get(&c->run,
                      "{\"kind\":\"%s\",\"alpha\":0.7,\"beta\":-0.575,\"particles\":%lld,"
                      "\"replicas\":%d,\"collisions\":%.17g,\"samples\":61,\"spacing\":\"log\","
                      "\"seed\":1%s}",
                      kind, md ? s->md_particles : s->dsmc_particles,
                      md ? s->md_replicas : s->dsmc_replicas, s->evo_nmax, extra);
}

void rp_fig4_runs(rp_ctx *c, rp_job *s[3])
{
    s[0] = rp_sim(c, "dsmc", 0.9, -0.75, 0);
    s[1] = rp_sim(c, "md", 0.9, -0.75, c->size->md_phi[0]);
    s[2] = rp_sim(c, "md", 0.9, -0.75, c->size->md_phi[1]);
}

double rp_maxwell(double x)
{
    return 4 / sqrt(M_PI) * x * x * exp(-x * x);
}

rp_job *rp_single(rp_ctx *c, double alpha, double beta, long long particles, double theta0,
                  int seed)
{
    double nmax = rp_sim_nmax(c, alpha, beta);
    return rp_job_get(&c->run,
                      "{\"kind\":\"dsmc\",\"alpha\":%.17g,\"beta\":%.17g,\"particles\":%lld,"
                      "\"replicas\":1,\"collisions\":%.17g,\"samples\":%d,\"spacing\":\"linear\","
                      "\"seed\":%d,\"theta0\":%.17g}",
                      alpha, beta, particles, nmax, sim_samples(nmax), seed, theta0);
}

/* ---- the driver */

/* Every check once: while planning it records its jobs, afterwards it judges. */
static void check_all(rp_ctx *c)
{
    for (int i = 0; i < rp_nclaims; i++) {
        rp_claim_out o;
        rp_claim_init(&o);
        rp_claims[i].check(c, &o);
        if (c->run.planning) {
            json_decref(o.gs), json_decref(o.dsmc), json_decref(o.md);
        } else {
            rp_claim_add(c, rp_claims[i].id, &o);
        }
    }
    rp_a02_question(c);
}

static int make_dir(const char *dir)
{
    if (mkdir(dir, 0755) == 0 || errno == EEXIST)
        return RG_EXIT_OK;
    char msg[1200];
    snprintf(msg, sizeof msg, "cannot create %s: %s", dir, strerror(errno));
    rg_client_print_error("io_error", msg, "out");
    return RG_EXIT_FAIL;
}

int rg_client_reproduce(const rg_cli_args *a, const rg_client_globals *g)
{
    rp_ctx c;
    memset(&c, 0, sizeof c);
    c.size = rp_size_named(rg_cli_value(a, "size"));
    c.out = rg_cli_value(a, "out");
    if (c.size == NULL)
        return rg_cli_usage_error("reproduce", "--size is quick, paper or full", "size");
    int ex = make_dir(c.out);
    if (ex != RG_EXIT_OK)
        return ex;
    const char *server = g->server;
    if (server == NULL || *server == '\0')
        server = getenv("ROUGHGAS_SERVER");
    rg_conn conn;
    if (server && *server) {
        ex = rg_client_connect(&conn, server, g);
        if (ex != RG_EXIT_OK)
            return ex;
        c.run.conn = &conn;
    }
    c.claims = json_array();
    c.figures = json_array();
    c.run.planning = 1;
    check_all(&c);
    c.run.planning = 0;
    ex = rp_runner_execute(&c.run);
    if (ex == RG_EXIT_OK) {
        json_array_clear(c.claims);
        check_all(&c);
        ex = rp_figures(&c);
    }
    if (ex == RG_EXIT_OK)
        ex = rp_write_reports(&c);
    if (ex == RG_EXIT_OK)
        printf("%s/report.html\n%s/report.md\n%s/claims.json\n", c.out, c.out, c.out);
    if (ex == RG_EXIT_OK && c.run.failed) {
        char msg[160];
        snprintf(msg, sizeof msg, "%d job%s failed: the report leaves their numbers out",
                 c.run.failed, c.run.failed == 1 ? "" : "s");
        rg_client_print_error("incomplete", msg, "");
        ex = RG_EXIT_FAIL;
    }
    if (c.run.conn)
        rg_client_disconnect(c.run.conn);
    rp_runner_free(&c.run);
    json_decref(c.claims), json_decref(c.a02), json_decref(c.figures);
    return ex;
}

void rg_client_reproduce_help(FILE *f)
{
    fputs("the sizes (every run of every claim takes its size from one row):\n", f);
    for (const rp_size *s = rp_sizes; s->name; s++)
        fprintf(f, "  %-6s DSMC %lld x %d (stationary runs: %s), MD %lld x %d at phi %g and %g, "
                   "N_max %g x GS N_r in [%g, %g]: %s\n",
                s->name, s->dsmc_particles, s->dsmc_replicas, s->precision + 1, s->md_particles,
                s->md_replicas, s->md_phi[0], s->md_phi[1], s->nmax_factor, s->nmax_min,
                s->nmax_cap, s->estimate);
}
