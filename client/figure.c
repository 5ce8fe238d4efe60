/* figure.c — `roughgas figure 1|2|3|4|map|all`: the paper's four figures with this project's
 * numbers (and the (alpha, beta) maps), rendered by gnuplot (Debian's gnuplot-nox). Here the figure table (one row per
 * figure: what it runs on the daemon, its data files, its gnuplot script) and the driver; the
 * rows are in figure_rows.c, the data files in figure_data.c, the scripts in figure_gnuplot.c.
 *
 * The Grad–Sonine lines are ordinary theory jobs run here through rg_job_run (no daemon needed).
 * With a daemon (--server URL or $ROUGHGAS_SERVER) the simulation points are added: DSMC jobs
 * and sweeps (and MD with --md) submitted through the daemon's cache, so that a second run
 * computes nothing new, at the sizes of --particles, --replicas, --collisions (N_max). Every
 * figure is written as data files (.dat, one block per curve, gnuplot's `index`) and a gnuplot
 * script (.gp) next to the image, so that a user can restyle and plot again with `gnuplot
 * figN.gp`; the simulation numbers are the stored results, with their job ids.
 */
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

#include "cli.h"
#include "figure.h"
#include "job.h"

/* The figures, in the order of their numbers. */
static const fig_row figures[] = {
    {"1", "fig1", "theta and the four cumulants vs N at (alpha, beta) = (0.7, -0.575)",
     fig1_submit, fig1_data, fig1_script, 0},
    {"2", "fig2", "N_r and -1/Re(s) vs beta at alpha = 0.9, 0.7; inset: N_r vs alpha at beta = 0",
     fig2_submit, fig2_data, fig2_script, 0},
    {"3", "fig3", "the stationary cumulants and theta vs beta; inset: beta_max(alpha) of a02",
     fig3_submit, fig3_data, fig3_script, 0},
    {"4", "fig4", "the marginals phi_c, phi_w at (0.9, -0.75) beside the Maxwellian",
     fig4_submit, fig4_data, fig4_script, 0},
    {"map", "map", "maps of the GS a02, theta and N_r over (alpha, beta), with beta_max(alpha)",
     map_submit, map_data, map_script, 1},
};
#define NFIGURES (int)(sizeof figures / sizeof *figures)

/* ---- simulation points through the daemon */

/* A simulation job body at the figure's sizes; the caller sets alpha and beta. */
static json_t *sim_body(const fig_opts *o, const sim_kind *k)
{
    return json_pack("{s:s,s:I,s:i,s:f}", "kind", k->kind, "particles", (json_int_t)o->particles,
                     "replicas", o->replicas, "collisions", o->collisions);
}

/* POSTs body (taken) to path; *id is the new (or cached) job's or sweep's id. */
static int submit(const fig_opts *o, const char *path, json_t *body, long long *id)
{
    if (body == NULL) {
        rg_client_print_error("out_of_memory", "out of memory building a job body", "");
        return RG_EXIT_FAIL;
    }
    json_t *ans;
    int ex = rg_client_call(o->conn, "POST", path, body, &ans);
    if (ex == RG_EXIT_OK) {
        *id = json_integer_value(json_object_get(ans, "id"));
        if (*id <= 0) {
            rg_client_print_error("bad_response", "the daemon's answer has no id", "id");
            ex = RG_EXIT_FAIL;
        }
    }
    json_decref(ans);
    return ex;
}

int fig_submit_job(const fig_opts *o, const sim_kind *k, double alpha, double beta,
                   long long *id)
{
    json_t *b = sim_body(o, k);
    if (b && (json_object_set_new(b, "alpha", json_real(alpha)) ||
              json_object_set_new(b, "beta", json_real(beta)))) {
        json_decref(b);
        b = NULL;
    }
    return submit(o, "/v1/jobs", b, id);
}

int fig_submit_sweep(const fig_opts *o, const sim_kind *k, const double *alphas, int na,
                     const double *betas, int nb, long long *id)
{
    json_t *b = sim_body(o, k);
    if (b && (json_object_set_new(b, "alpha", rg_json_array_of(alphas, na)) ||
              json_object_set_new(b, "beta", rg_json_array_of(betas, nb)))) {
        json_decref(b);
        b = NULL;
    }
    return submit(o, "/v1/sweeps", b, id);
}

int fig_await(const fig_opts *o, const char *what, long long id, json_t **out)
{
    char path[64];
    snprintf(path, sizeof path, "/v1/%s/%lld", what, id);
    return rg_client_await(o->conn, path, out);
}

int fig_fetch(const fig_opts *o, json_t **out, const char *fmt, long long id)
{
    char path[160];
    snprintf(path, sizeof path, fmt, id);
    return rg_client_call(o->conn, "GET", path, NULL, out);
}

void fig_job_missing(fig_opts *o, const sim_kind *k, long long id, const json_t *job)
{
    char ending[200], msg[300];
    const char *field;
    rg_client_ending(job, ending, sizeof ending, &field);
    snprintf(msg, sizeof msg, "%s job %lld ended %s: its points are left out", k->label, id,
             ending);
    rg_client_print_error("job_failed", msg, "");
    o->missing++;
}

/* ---- the options and the driver */

void rg_client_figure_help(FILE *f)
{
    fputs("the figures (each FIG.png with FIG.gp and its .dat files beside it):\n", f);
    for (int k = 0; k < NFIGURES; k++)
        fprintf(f, "  %-22s %s\n", figures[k].which, figures[k].summary);
}

/* A whole number in [lo, hi] from a flag's text into *x; else the usage error printed. */
static int whole_flag(const rg_cli_args *a, const char *flag, double lo, double hi, double *x)
{
    const char *v = rg_cli_value(a, flag);
    char *end;
    *x = strtod(v, &end);
    if (*v && *end == '\0' && *x == floor(*x) && *x >= lo && *x <= hi)
        return RG_EXIT_OK;
    char msg[160];
    snprintf(msg, sizeof msg, "--%s takes a whole number from %g to %g, got \"%.40s\"", flag, lo,
             hi, v);
    return rg_cli_usage_error("figure", msg, flag);
}

/* The figure's options from the flags (the daemon's sizes checked further there, by name). */
static int read_options(const rg_cli_args *a, fig_opts *o)
{
    memset(o, 0, sizeof *o);
    o->dir = rg_cli_value(a, "out");
    o->format = rg_cli_value(a, "format");
    double w, h, particles, replicas, grid;
    int ex = whole_flag(a, "width", 200, 10000, &w);
    if (ex == RG_EXIT_OK)
        ex = whole_flag(a, "grid", 2, 100, &grid);
    if (ex == RG_EXIT_OK)
        ex = whole_flag(a, "height", 150, 10000, &h);
    if (ex == RG_EXIT_OK)
        ex = whole_flag(a, "particles", 2, 1e15, &particles);
    if (ex == RG_EXIT_OK)
        ex = whole_flag(a, "replicas", 1, 1e6, &replicas);
    if (ex != RG_EXIT_OK)
        return ex;
    const char *c = rg_cli_value(a, "collisions");
    char *end;
    o->collisions = strtod(c, &end);
    if (!*c || *end != '\0' || !isfinite(o->collisions) || !(o->collisions > 0))
        return rg_cli_usage_error("figure", "--collisions takes a number above 0", "collisions");
    o->width = (int)w, o->height = (int)h, o->grid = (int)grid;
    o->particles = (long long)particles, o->replicas = (int)replicas;
    return RG_EXIT_OK;
}

/* Submits everything the wanted figures need before waiting for any of it, so that the
 * daemon's workers are busy while the client waits figure by figure. */
static int submit_all(fig_opts *o, const int *want)
{
    for (int i = 0; i < o->nkinds; i++)
        for (int f = 0; f < NFIGURES; f++)
            if (want[f]) {
                int ex = figures[f].submit(o, &o->kinds[i]);
                if (ex != RG_EXIT_OK)
                    return ex;
            }
    return RG_EXIT_OK;
}

/* One figure: its data files, its script, the image. */
static int draw(fig_opts *o, const fig_row *f)
{
    int ex = f->data(o);
    if (ex != RG_EXIT_OK)
        return ex;
    FILE *gp = fig_script(o, f->name);
    if (gp == NULL)
        return RG_EXIT_FAIL;
    f->script(gp, o);
    fclose(gp);
    return fig_render(o, f->name);
}

int rg_client_figure(const rg_cli_args *a, const rg_client_globals *g)
{
    fig_opts o;
    int ex = read_options(a, &o);
    if (ex != RG_EXIT_OK)
        return ex;
    const char *which = a->rest[0];
    int all = strcmp(which, "all") == 0, want[NFIGURES], any = 0;
    for (int k = 0; k < NFIGURES; k++) {
        want[k] = (all && !figures[k].not_in_all) || strcmp(which, figures[k].which) == 0;
        any |= want[k];
    }
    if (!any)
        return rg_cli_usage_error("figure", "the figure is 1, 2, 3, 4, map or all", "");
    if (mkdir(o.dir, 0755) != 0 && errno != EEXIST) {
        char msg[1200];
        snprintf(msg, sizeof msg, "cannot create %s: %s", o.dir, strerror(errno));
        rg_client_print_error("io_error", msg, "out");
        return RG_EXIT_FAIL;
    }
    /* A daemon (--server, else $ROUGHGAS_SERVER) adds the simulation points; without one the
     * figures are the theory's alone. */
    const char *server = g->server;
    if (server == NULL || *server == '\0')
        server = getenv("ROUGHGAS_SERVER");
    int md = rg_cli_given(a, "md");
    if (md && (server == NULL || *server == '\0'))
        return rg_cli_usage_error("figure",
                                  "--md needs a daemon (--server URL): simulations run there", "md");
    rg_conn conn;
    if (server && *server) {
        ex = rg_client_connect(&conn, server, g);
        if (ex != RG_EXIT_OK)
            return ex;
        o.conn = &conn;
        o.kinds[o.nkinds++] = (sim_kind){"dsmc", "DSMC", 7, 0, 0, 0, 0};
        if (md)
            o.kinds[o.nkinds++] = (sim_kind){"md", "MD", 4, 0, 0, 0, 0};
        ex = submit_all(&o, want);
    }
    int submitted = ex == RG_EXIT_OK;
    for (int k = 0; submitted && k < NFIGURES; k++)
        if (want[k]) {
            int r = draw(&o, &figures[k]);
            if (r != RG_EXIT_OK)
                ex = r;
        }
    if (o.conn)
        rg_client_disconnect(o.conn);
    if (ex == RG_EXIT_OK && o.missing) {
        char msg[160];
        snprintf(msg, sizeof msg, "%d simulation job%s did not succeed: the figures leave "
                                  "their points out", o.missing, o.missing == 1 ? "" : "s");
        rg_client_print_error("incomplete", msg, "");
        ex = RG_EXIT_FAIL;
    }
    return ex;
}
